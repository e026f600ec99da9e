# Benchmark programs, each writing JSON and a section of bench/results/REPORT.md.
if(FWVR_NATIVE)
  set(FWVR_BENCH_NATIVE 1)
else()
  set(FWVR_BENCH_NATIVE 0)
endif()

# fwvr_add_bench(TARGET OUTPUT_NAME SOURCES...): one benchmark executable with the shared
# definitions (source and data directories, build type, -march=native of the library).
function(fwvr_add_bench target output)
  add_executable(${target} ${ARGN})
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${output})
  target_compile_definitions(${target} PRIVATE
    FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    FWVR_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
    FWVR_LIB_NATIVE=${FWVR_BENCH_NATIVE}
    FWVR_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
  target_compile_options(${target} PRIVATE ${FWVR_WARNINGS})
  target_link_libraries(${target} PRIVATE fwvr OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json CLI11::CLI11)
endfunction()

# fwvr-bench: the FVR stages (issue 2) and the OpenCL slice kernel against the library's
# C++/OpenMP reference loop side by side. host/ is private to the library; the bench uses
# its internal pieces (spectrum, slice extractor, reference loop), which it exports.
fwvr_add_bench(fwvr_bench fwvr-bench fwvr_bench.cpp bench_support.cpp)
target_include_directories(fwvr_bench PRIVATE ${CMAKE_SOURCE_DIR}/host)
target_compile_definitions(fwvr_bench PRIVATE CL_TARGET_OPENCL_VERSION=120 CL_USE_DEPRECATED_OPENCL_1_2_APIS)
target_link_libraries(fwvr_bench PRIVATE OpenCL::OpenCL)

# fwvr-table1: the paper's Table I for FWVR (Algorithm 2, issue 3): per-stage and
# cumulative times to each level, both reconstruction schemes, errors vs M. Public API only.
fwvr_add_bench(fwvr_table1 fwvr-table1 fwvr_table1.cpp bench_support.cpp)

# compact-bench (issue 6): int16 spectrum error on the CThead, bytes per voxel, peak RSS
# and timings of a 512³ phantom (float32 and int16, each in a child process).
fwvr_add_bench(compact_bench compact-bench compact_bench.cpp bench_support.cpp)

# fwvr-interp-bench: Algorithm 3 (view interpolation, issue 4): Figs. 3–5 accuracy vs direct
# FWVR and frame / stack-build times. Public API only.
fwvr_add_bench(fwvr_interp_bench fwvr-interp-bench interp_bench.cpp bench_support.cpp)

# fwvr-pareto (issue 5): accuracy-speed Pareto chart on the Gaussian-blob phantom — every
# slice kernel x padding x deapodisation and the ray caster; chart by bench/plot_pareto.py.
fwvr_add_bench(fwvr_pareto fwvr-pareto fwvr_pareto.cpp bench_support.cpp)

# fwvr-peers (issue 5): FVR against plastimatch's DRR, the library's ray caster and FINUFFT,
# side by side in one run (peers missing on the machine are reported as skipped). Uses the
# library's slice internals (like fwvr-bench) to dump the slice points for FINUFFT.
fwvr_add_bench(fwvr_peers fwvr-peers peers_bench.cpp peers_tools.cpp bench_support.cpp)
target_include_directories(fwvr_peers PRIVATE ${CMAKE_SOURCE_DIR}/host)
target_compile_definitions(fwvr_peers PRIVATE CL_TARGET_OPENCL_VERSION=120 CL_USE_DEPRECATED_OPENCL_1_2_APIS)
target_link_libraries(fwvr_peers PRIVATE OpenCL::OpenCL)

# fwvr-scaling (issue 5): preprocessing, frame time and memory vs N (64³ … 512³) for every method,
# fitted growth exponents; chart by bench/plot_scaling.py.
fwvr_add_bench(fwvr_scaling fwvr-scaling scaling_bench.cpp bench_support.cpp)

# fwvr-stability (issue 5): where methods fail — no padding (ghost energy), no deapodisation
# (dishing), M too deep, coarse angle grids, the pole; charts by bench/plot_stability.py.
fwvr_add_bench(fwvr_stability fwvr-stability stability_bench.cpp bench_support.cpp)

# fwvr-stream-bench (issue 7): progressive coefficient streaming over a throttled loopback link
# vs the uncompressed final image; uses host/net/ for the baseline's raw frame server.
fwvr_add_bench(fwvr_stream_bench fwvr-stream-bench stream_bench.cpp bench_support.cpp)
target_include_directories(fwvr_stream_bench PRIVATE ${CMAKE_SOURCE_DIR}/host)
