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
