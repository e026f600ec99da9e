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
fwvr_add_bench(fwvr_interp_bench fwvr-interp-bench interp_bench.cpp)

# fwvr-pareto (issue 5): accuracy-speed Pareto chart on the Gaussian-blob phantom — every
# slice kernel x padding x deapodisation and the ray caster; chart by bench/plot_pareto.py.
fwvr_add_bench(fwvr_pareto fwvr-pareto fwvr_pareto.cpp bench_support.cpp)
