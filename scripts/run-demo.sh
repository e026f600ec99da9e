#!/usr/bin/env bash
# The main job: set up, build, then render the built-in phantoms and, when a CT head is found,
# the real CT heads to PNG in OUTDIR (default demo-out/), plus a progressive FWVR montage of
# the CThead.
#   scripts/run-demo.sh [OUTDIR [DATA]]
# DATA: a directory holding the CT heads or one volume file; default $FWVR_DATA_DIR, else
# ../shared/data beside the checkout when it exists. Where to get one: docs/data.md.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/build.sh
out=${1:-demo-out}
data=${2:-${FWVR_DATA_DIR:-}}
[[ -z "$data" && -d ../shared/data ]] && data=../shared/data
build/fwvr demo -o "$out" ${data:+--data "$data"}
head=""
if [[ -d "$data" ]]; then
  head=$data/ct_head_cthead_stanford_256x256x113_uint16le.nhdr
elif [[ -f "$data" ]]; then
  head=$data
fi
if [[ -n "$head" && -f "$head" ]]; then
  build/fwvr progressive "$head" --theta 90 --phi 166 -o "$out/cthead_progressive"
fi
echo "open $out/*.png"
