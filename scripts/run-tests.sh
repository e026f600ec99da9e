#!/usr/bin/env bash
# Set up, build, and run the whole test suite: the C++ tests with CTest, then the Python
# package's tests (scripts/run-python-tests.sh: venv build/py-venv, pip install ., pytest).
# CTest's results also go to build/ctest-junit.xml; tests that lack their data or a
# dependency are reported skipped there and listed at the end (scripts/check-junit-skips.py),
# and under CI=true a skipped test fails the run (scripts/run-python-tests.sh does the same
# for pytest's skips).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure --output-junit "$PWD/build/ctest-junit.xml"
bash scripts/run-python-tests.sh
skip_check=()
[ "${CI:-}" = true ] && skip_check=(--fail)
/usr/bin/python3 scripts/check-junit-skips.py build/ctest-junit.xml "${skip_check[@]}"
