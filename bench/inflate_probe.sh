#!/usr/bin/env bash
# Compiles bench/inflate_probe.cpp (needs libdeflate-dev, zlib1g-dev) and runs it on the
# CThead's gzip payload of ../shared/data (14 811 136 bytes inflated). Prints one JSON line.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
file=${FILE:-${FWVR_DATA_DIR:-$root/../shared/data}/ct_head_cthead_stanford_256x256x113_uint16le.raw.gz}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/fwvr-inflate.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
c++ -O2 -std=c++20 -o "$tmp/probe" "$root/bench/inflate_probe.cpp" -ldeflate -lz
"$tmp/probe" "$file" "${BYTES:-14811136}" "${ROUNDS:-7}"
