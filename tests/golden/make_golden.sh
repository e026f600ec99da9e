#!/usr/bin/env bash
# Records tests/golden/*.npy with the fwvr CLI given as $1 (default build/fwvr): run it only
# when a change is meant to alter images, and say so in the commit message.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
# The test suite plans FFTW with FFTW_ESTIMATE (tests/CMakeLists.txt): measured plans may
# pick other codelets and round differently.
export FWVR_FFTW_PLANNER=estimate
cli=$(realpath "${1:-../../build/fwvr}")
grep -v '^#' cases.txt | while IFS='|' read -r name args; do
  name=$(echo "$name" | xargs)
  # shellcheck disable=SC2086
  "$cli" render $args -o "$name.npy" </dev/null >/dev/null
done
{ grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'; "$cli" devices | sed -n 1p; } > recorded_on.txt
