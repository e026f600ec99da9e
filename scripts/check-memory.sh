#!/usr/bin/env bash
# Memory checks of the test suite.
#
#  1. valgrind (memcheck, --leak-check=full, --error-exitcode=1) on the CPU-only tests of
#     the Release build: tags [io], [fuzz], [phantom], [metrics], [values].
#     EXCLUDED from valgrind: every test that opens an OpenCL device ([cli], the renderer
#     and device tests, ...). PoCL JIT-compiles kernels with LLVM, keeps per-process
#     caches, device threads and ICD loader state that are never freed, and runs
#     code valgrind cannot follow well; that would drown real findings in driver noise and
#     take far too long. The CPU-only tests cover the parsers, decompression, voxel
#     conversion, image writers, phantoms, metrics and value maps: all of our host code that
#     handles untrusted input. (The test binary still links libOpenCL, but these tests never
#     call it.) Valgrind also runs without debug info in Release; use a RelWithDebInfo build
#     dir for readable stacks.
#
#  2. The WHOLE suite (every test, OpenCL included) under the ASan+UBSan build
#     (-DFWVR_SANITIZE=ON, built in ASAN_DIR if missing). Out-of-bounds accesses,
#     use-after-free and undefined behaviour are reported everywhere, our code or not.
#     Leaks are checked too, but leaks whose allocation stack lies inside the OpenCL driver
#     stack (PoCL, the ICD loader, LLVM/Clang inside PoCL, hwloc, clFFT's plan cache) are
#     suppressed: those are the driver's own allocations, kept for the process lifetime,
#     not ours. Leaks from libfwvr or the tests themselves are still reported and fail.
#     The fwvr CLI spawned by the [cli] tests is the ASan build too and inherits the same
#     options, so a leak or error there fails its test through the exit code.
#
# Usage: scripts/check-memory.sh [BUILD_DIR [ASAN_DIR]]   (defaults: build, build-asan)
# Environment: JOBS (default 2) for building ASAN_DIR; SKIP_VALGRIND=1 or SKIP_ASAN=1.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-build}
asan=${2:-build-asan}
case $build in /*) ;; *) build=$root/$build ;; esac
case $asan in /*) ;; *) asan=$root/$asan ;; esac
jobs=${JOBS:-2}
# ~[stream]: the stream decoders' fuzz test renders its messages first, so it opens OpenCL.
cpu_tags="[io]~[stream],[fuzz]~[stream],[phantom]~[stream],[metrics]~[stream],[values]~[stream]"
status=0

tmp=$(mktemp -d "${TMPDIR:-/tmp}/fwvr-memcheck.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

if [ "${SKIP_VALGRIND:-0}" != 1 ]; then
  echo "=== valgrind memcheck: $cpu_tags ($build/tests/fwvr_tests)"
  command -v valgrind > /dev/null || { echo "check-memory: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
  [ -x "$build/tests/fwvr_tests" ] || { echo "check-memory: $build/tests/fwvr_tests not built" >&2; exit 1; }
  t0=$SECONDS
  # One suppression: OpenMP's thread pool (libgomp) never joins its worker threads, so the
  # TLS block pthread_create allocates for each (allocate_dtv) is "possibly lost" at exit.
  # Everything else, definite and possible leaks included, counts as an error.
  cat > "$tmp/valgrind.supp" <<'SUPP'
{
   libgomp-thread-pool-tls
   Memcheck:Leak
   match-leak-kinds: possible
   ...
   fun:_dl_allocate_tls
   ...
   fun:pthread_create*
   obj:*/libgomp.so*
}
SUPP
  if valgrind --error-exitcode=1 --leak-check=full --suppressions="$tmp/valgrind.supp" \
       --num-callers=30 --log-file="$tmp/valgrind.log" \
       "$build/tests/fwvr_tests" "$cpu_tags"; then
    echo "valgrind: clean ($((SECONDS - t0)) s)"
  else
    status=1
    echo "valgrind: FAILED ($((SECONDS - t0)) s); its report:" >&2
    cat "$tmp/valgrind.log" >&2
  fi
  grep -E "ERROR SUMMARY|definitely lost|indirectly lost|possibly lost|suppressed:" "$tmp/valgrind.log" || true
fi

if [ "${SKIP_ASAN:-0}" != 1 ]; then
  echo "=== ASan+UBSan: the whole suite ($asan/tests/fwvr_tests)"
  if [ ! -x "$asan/tests/fwvr_tests" ]; then
    cmake -S "$root" -B "$asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFWVR_SANITIZE=ON -DFWVR_BUILD_BENCH=OFF > /dev/null
  fi
  cmake --build "$asan" -j "$jobs" --target fwvr_tests > "$tmp/asan-build.log" \
    || { tail -n 50 "$tmp/asan-build.log" >&2; echo "check-memory: building $asan failed" >&2; exit 1; }
  # Driver-side allocations (see the header comment): suppressed by library name.
  cat > "$tmp/lsan.supp" <<'SUPP'
leak:libpocl
leak:libOpenCL
leak:libLLVM
leak:libclang
leak:libclFFT
leak:libhwloc
leak:libltdl
leak:libgomp
SUPP
  t0=$SECONDS
  # new_delete_type_mismatch=0: clFFT itself (FFTRepo::deletePlan, called from
  # clfftDestroyPlan) deletes its plan objects through a pointer of another type; that bug
  # is inside libclFFT.so, not in fwvr, and would otherwise abort the first clFFT test.
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=1:new_delete_type_mismatch=0 \
     LSAN_OPTIONS="suppressions=$tmp/lsan.supp:print_suppressions=0" \
     UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
     "$asan/tests/fwvr_tests"; then
    echo "ASan+UBSan whole suite: clean ($((SECONDS - t0)) s)"
  else
    status=1
    echo "ASan+UBSan whole suite: FAILED ($((SECONDS - t0)) s)" >&2
  fi
fi
exit $status
