#!/usr/bin/env bash
# Installs the optional peers of the benchmark suite (bench/peers_bench.cpp, issue 5):
#   - plastimatch (Debian package): the spatial-domain DRR peer;
#   - FINUFFT (PyPI) in a virtual environment inside the build directory, on top of Debian's
#     python3 with its numpy/matplotlib (--system-site-packages), so no system Python is
#     modified: BUILD_DIR/peers-venv/bin/python (BUILD_DIR defaults to build-bench).
# Not part of scripts/install-deps.sh: the library, tests and CI do not need them; a peer
# that is missing is reported as skipped by `fwvr-bench peers`. Idempotent.
# Usage: scripts/install-peers.sh            (as root or with sudo)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"

missing=()
for p in plastimatch python3-venv python3-numpy python3-matplotlib; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-peers: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-peers: plastimatch present"
fi

venv="$build/peers-venv"
if ! "$venv/bin/python" -c 'import finufft' >/dev/null 2>&1; then
  mkdir -p "$build"
  /usr/bin/python3 -m venv --system-site-packages "$venv"
  "$venv/bin/pip" install -q finufft
fi
echo "install-peers: $("$venv/bin/python" -c 'import finufft, numpy; print("finufft", finufft.__version__, "numpy", numpy.__version__)') in $venv"
