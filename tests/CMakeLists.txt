find_package(Catch2 2 REQUIRED)
include(Catch)
file(GLOB FWVR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(fwvr_tests main.cpp ${FWVR_TEST_SOURCES})
target_include_directories(fwvr_tests PRIVATE ${CMAKE_SOURCE_DIR}/host ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(fwvr_tests PRIVATE
  FWVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FWVR_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
  FWVR_CLI="$<TARGET_FILE:fwvr_cli>")
target_compile_definitions(fwvr_tests PRIVATE CL_TARGET_OPENCL_VERSION=120 CL_USE_DEPRECATED_OPENCL_1_2_APIS)
# The stage tests call host/'s internal interfaces (device buffers, slice tables), which
# libfwvr.so does not export: they link the same objects as a static archive.
target_link_libraries(fwvr_tests PRIVATE fwvr_internal Catch2::Catch2 OpenCL::OpenCL nlohmann_json::nlohmann_json)
add_dependencies(fwvr_tests fwvr_cli)
# Estimated FFTW plans: the same bits on every run (golden images) and no measuring per size.
catch_discover_tests(fwvr_tests PROPERTIES TIMEOUT 600 ENVIRONMENT FWVR_FFTW_PLANNER=estimate)
# fwvr view in headless Chromium (tests/browser/test_viewer.py); exit 77 = skipped when Chromium,
# chromedriver or Selenium is missing. The screenshot goes to build/test-artifacts/viewer.png.
# Debian's /usr/bin/python3 (its numpy and selenium packages), as bench/run_bench.sh uses it.
find_program(FWVR_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(FWVR_SYSTEM_PYTHON)
  add_test(NAME browser_viewer
           COMMAND ${FWVR_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/browser/test_viewer.py $<TARGET_FILE:fwvr_cli>
                   ${CMAKE_BINARY_DIR}/test-artifacts)
  set_tests_properties(browser_viewer PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
                       ENVIRONMENT "FWVR_FFTW_PLANNER=estimate;PYTHONDONTWRITEBYTECODE=1")
endif()

# The MPI layer (fwvr_mpi and `mpirun -np K fwvr ...`): only in builds with FWVR_MPI.
if(FWVR_MPI)
  add_executable(mpi_api_check mpi/mpi_api_check.cpp)
  target_link_libraries(mpi_api_check PRIVATE fwvr_mpi)
  foreach(k 1 2 3)
    add_test(NAME mpi_api_np${k}
             COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe ${MPIEXEC_NUMPROC_FLAG} ${k} $<TARGET_FILE:mpi_api_check>)
    set_tests_properties(mpi_api_np${k} PROPERTIES TIMEOUT 120 ENVIRONMENT
                         "FWVR_FFTW_PLANNER=estimate;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
  endforeach()
  foreach(case batch spectrum stack badfile killed hang)
    add_test(NAME mpi_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_check.sh $<TARGET_FILE:fwvr_cli> ${case})
    set_tests_properties(mpi_${case} PROPERTIES TIMEOUT 300 ENVIRONMENT FWVR_FFTW_PLANNER=estimate)
  endforeach()
endif()
