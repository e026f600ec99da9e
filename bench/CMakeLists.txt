# fwvr-bench: one harness (harness.cpp) and one file per study, all through the public API
# and fwvr/experimental/; bench/run_bench.sh runs every study, bench/plots.py draws the charts
# and bench/summarize.py writes bench/results/REPORT.md from the JSON they leave.
file(GLOB FWVR_BENCH_STUDIES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/study_*.cpp)
add_executable(fwvr_bench harness.cpp ${FWVR_BENCH_STUDIES})
set_target_properties(fwvr_bench PROPERTIES OUTPUT_NAME fwvr-bench)
if(FWVR_NATIVE)
  set(FWVR_BENCH_NATIVE 1)
else()
  set(FWVR_BENCH_NATIVE 0)
endif()
target_compile_definitions(fwvr_bench PRIVATE FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FWVR_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data" FWVR_LIB_NATIVE=${FWVR_BENCH_NATIVE}
  FWVR_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}" FWVR_CLI="$<TARGET_FILE:fwvr_cli>")
add_dependencies(fwvr_bench fwvr_cli)  # the peers study times whole `fwvr render` processes
target_compile_options(fwvr_bench PRIVATE ${FWVR_WARNINGS})
target_link_libraries(fwvr_bench PRIVATE fwvr OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json CLI11::CLI11)
