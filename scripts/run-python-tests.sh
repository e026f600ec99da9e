#!/usr/bin/env bash
# The Python package's tests: a venv build/py-venv from Debian's python3 (python3-venv), the
# build requirements from PyPI, the package built from this checkout by pip (scikit-build-core,
# incremental build tree build-py/), then pytest python/tests. scripts/run-tests.sh calls it.
# A missing dependency (the venv cannot be made, PyPI cannot be reached) skips the tests with
# one "SKIPPED" line and exit 0 on a developer machine, and fails (exit 1) under CI=true,
# where a skip would let a green run leave the Python package untested. pytest lists the
# reason of every test it skips (-rs); under CI=true a skipped test fails the run too
# (build/pytest-junit.xml, scripts/check-junit-skips.py).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
# build-py/ compiles the objects build/ already compiled: with the base directory set, ccache sees
# the same relative paths and serves them (a cold CI machine: ~5 min of compiling saved).
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(pwd)}
# ... and the same compiler path (ccache hashes it): CMake's default c++, not the x86_64-linux-gnu-g++
# that Python's sysconfig would hand scikit-build-core.
export CC=${CC:-cc} CXX=${CXX:-c++}
venv=build/py-venv
py=/usr/bin/python3
[ -x "$py" ] || py=python3
pipq=(--disable-pip-version-check -q)
# One line naming what is missing; exit 0 (skipped) unless CI=true.
missing_dependency() {
  if [ "${CI:-}" = true ]; then
    echo "python tests: FAILED, a dependency is missing under CI=true: $1" >&2
    exit 1
  fi
  echo "python tests: SKIPPED ($1)"
  exit 0
}
if [ ! -x "$venv/bin/python" ]; then
  mkdir -p build
  if ! "$py" -m venv "$venv"; then
    missing_dependency "cannot create the venv $venv: install python3-venv"
  fi
fi
if ! "$venv/bin/pip" install "${pipq[@]}" "scikit-build-core>=0.10" "nanobind>=2.0" numpy pytest tqdm; then
  missing_dependency "cannot install the build requirements from PyPI: no network?"
fi
# Optional: the SimpleITK round-trip test skips without it.
"$venv/bin/pip" install "${pipq[@]}" SimpleITK || echo "python tests: SimpleITK not installed (its test skips)"
# PyTorch for fwvr.torch's tests (the fwvr[torch] extra): from PyPI its CPU build still pulls the
# CUDA libraries, ~6 GB and ~2.5 min on a fresh machine (measured: 2 min 27 s), so it is
# installed under CI=true, where a skipped test fails the run, or when FWVR_PY_TORCH=1; a
# developer machine without it skips the torch tests.
if [ "${CI:-}" = true ] || [ "${FWVR_PY_TORCH:-}" = 1 ]; then
  if ! "$venv/bin/python" -c "import torch" 2> /dev/null; then
    torch_start=$SECONDS
    "$venv/bin/pip" install "${pipq[@]}" torch || missing_dependency "cannot install torch from PyPI"
    echo "python tests: torch installed in $((SECONDS - torch_start)) s"
  fi
fi
# Optional: the NIfTI test writes its files with nibabel and skips without it.
"$venv/bin/pip" install "${pipq[@]}" nibabel || echo "python tests: nibabel not installed (the NIfTI test skips)"
# Optional: fwvr.mpi's test needs mpi4py built against the system's MPI (the mpirun on PATH):
# Debian's python3-mpi4py, made visible to the venv alone (a .pth naming a directory that holds
# only it, not the rest of dist-packages). A PyPI wheel would bring an MPI of its own, and a
# source build costs minutes. The test skips without it.
debian_mpi4py=/usr/lib/python3/dist-packages/mpi4py
if [ -d "$debian_mpi4py" ] && ! "$venv/bin/python" -c "import mpi4py" 2> /dev/null; then
  mkdir -p "$venv/debian-mpi4py"
  ln -sfn "$debian_mpi4py" "$venv/debian-mpi4py/mpi4py"
  site=$("$venv/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
  echo "$(cd "$venv/debian-mpi4py" && pwd)" > "$site/debian-mpi4py.pth"
  "$venv/bin/python" -c "import mpi4py.MPI" 2> /dev/null || echo "python tests: Debian's mpi4py does not load (its test skips)"
fi
start=$SECONDS
# --no-build-isolation: the requirements above, so build-py/ stays valid between runs.
# build/'s -Werror (CI) for build-py/ too: the same compile flags, so ccache serves build/'s objects.
if grep -q '^FWVR_WERROR:BOOL=ON' build/CMakeCache.txt 2>/dev/null; then
  export CMAKE_ARGS="${CMAKE_ARGS:-} -DFWVR_WERROR=ON"
fi
"$venv/bin/pip" install "${pipq[@]}" --no-build-isolation .
echo "python tests: package built and installed in $((SECONDS - start)) s"
command -v ccache > /dev/null && ccache --show-stats 2>/dev/null | grep -iE "hit|miss" | head -n 4 || true
FWVR_FFTW_PLANNER=estimate "$venv/bin/python" -m pytest -q -rs -p no:cacheprovider --junitxml=build/pytest-junit.xml \
  python/tests
# Under CI=true every Python test is expected to run (data, SimpleITK, mpi4py installed).
skip_check=()
[ "${CI:-}" = true ] && skip_check=(--fail)
"$py" scripts/check-junit-skips.py build/pytest-junit.xml "${skip_check[@]}"
