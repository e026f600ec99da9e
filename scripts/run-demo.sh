#!/usr/bin/env bash
# The main job: set up, build, then render the built-in phantoms and (when ../shared/data
# is present) the two real CT heads to PNG in demo-out/, plus a progressive FWVR montage.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/build.sh
out=${1:-demo-out}
build/fwvr demo -o "$out" --data ../shared/data
head=../shared/data/ct_head_cthead_stanford_256x256x113_uint16le.nhdr
if [ -f "$head" ]; then
  build/fwvr progressive "$head" --theta 90 --phi 166 -o "$out/cthead_progressive"
fi
echo "open $out/*.png"
