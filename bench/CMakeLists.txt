# Benchmark programs. fwvr-bench measures the FVR stages (issue 2) and compares the
# OpenCL slice kernel with the library's C++/OpenMP reference loop side by side.
add_executable(fwvr_bench fwvr_bench.cpp bench_support.cpp)
set_target_properties(fwvr_bench PROPERTIES OUTPUT_NAME fwvr-bench)
# host/ is private to the library; the bench uses its internal pieces (spectrum,
# slice extractor, reference loop), which the shared library exports.
target_include_directories(fwvr_bench PRIVATE ${CMAKE_SOURCE_DIR}/host)
if(FWVR_NATIVE)
  set(FWVR_BENCH_NATIVE 1)
else()
  set(FWVR_BENCH_NATIVE 0)
endif()
target_compile_definitions(fwvr_bench PRIVATE
  CL_TARGET_OPENCL_VERSION=120 CL_USE_DEPRECATED_OPENCL_1_2_APIS
  FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FWVR_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
  FWVR_LIB_NATIVE=${FWVR_BENCH_NATIVE}
  FWVR_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_compile_options(fwvr_bench PRIVATE ${FWVR_WARNINGS})
target_link_libraries(fwvr_bench PRIVATE fwvr OpenCL::OpenCL OpenMP::OpenMP_CXX
                      nlohmann_json::nlohmann_json CLI11::CLI11)

# fwvr-table1: the paper's Table I for FWVR (Algorithm 2, issue 3): per-stage and
# cumulative times to each level, both reconstruction schemes, errors vs M. Public API only.
add_executable(fwvr_table1 fwvr_table1.cpp bench_support.cpp)
set_target_properties(fwvr_table1 PROPERTIES OUTPUT_NAME fwvr-table1)
target_compile_definitions(fwvr_table1 PRIVATE
  FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FWVR_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
  FWVR_LIB_NATIVE=${FWVR_BENCH_NATIVE}
  FWVR_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_compile_options(fwvr_table1 PRIVATE ${FWVR_WARNINGS})
target_link_libraries(fwvr_table1 PRIVATE fwvr OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json CLI11::CLI11)

# compact-bench (issue 6): int16 spectrum error on the CThead, bytes per voxel, peak RSS
# and timings of a 512³ phantom (float32 and int16, each in a child process).
add_executable(compact_bench compact_bench.cpp bench_support.cpp)
set_target_properties(compact_bench PROPERTIES OUTPUT_NAME compact-bench)
target_compile_definitions(compact_bench PRIVATE
  FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FWVR_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
  FWVR_LIB_NATIVE=${FWVR_BENCH_NATIVE}
  FWVR_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_compile_options(compact_bench PRIVATE ${FWVR_WARNINGS})
target_link_libraries(compact_bench PRIVATE fwvr OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json CLI11::CLI11)

# fwvr-interp-bench: Algorithm 3 (view interpolation, issue 4): Figs. 3–5 accuracy vs direct
# FWVR and frame / stack-build times. Public API only.
add_executable(fwvr_interp_bench interp_bench.cpp)
set_target_properties(fwvr_interp_bench PROPERTIES OUTPUT_NAME fwvr-interp-bench)
target_compile_definitions(fwvr_interp_bench PRIVATE
  FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FWVR_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")
target_compile_options(fwvr_interp_bench PRIVATE ${FWVR_WARNINGS})
target_link_libraries(fwvr_interp_bench PRIVATE fwvr nlohmann_json::nlohmann_json CLI11::CLI11)

# fwvr-pareto (issue 5): accuracy-speed Pareto chart on the Gaussian-blob phantom — every
# slice kernel x padding x deapodisation and the ray caster; chart by bench/plot_pareto.py.
add_executable(fwvr_pareto fwvr_pareto.cpp bench_support.cpp)
set_target_properties(fwvr_pareto PROPERTIES OUTPUT_NAME fwvr-pareto)
target_compile_definitions(fwvr_pareto PRIVATE
  FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FWVR_LIB_NATIVE=${FWVR_BENCH_NATIVE}
  FWVR_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_compile_options(fwvr_pareto PRIVATE ${FWVR_WARNINGS})
target_link_libraries(fwvr_pareto PRIVATE fwvr OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json CLI11::CLI11)
