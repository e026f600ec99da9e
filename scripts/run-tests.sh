#!/usr/bin/env bash
# Set up, build, and run the whole test suite: the C++ tests with CTest, then the Python
# package's tests (scripts/run-python-tests.sh: venv build/py-venv, pip install ., pytest).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure
bash scripts/run-python-tests.sh
