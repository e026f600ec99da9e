# A stand-alone consumer of the installed fwvr package: proves that find_package(fwvr)
# works from an installed (and moved) prefix and that fwvr::fwvr is all a user links.
# Built and run by scripts/check-consumer.sh; not part of the main build.
cmake_minimum_required(VERSION 3.20)
project(fwvr_consumer LANGUAGES CXX)

# Deliberately no CMAKE_CXX_STANDARD: the public headers must compile with the
# compiler's default standard (C++17 for GCC 12) or say what they need via the target.
find_package(fwvr 0.1 REQUIRED)
# The application runs OpenCL itself (its own context and queue, handed to Device::wrap).
find_package(OpenCL REQUIRED)

add_executable(app main.cpp)
target_compile_definitions(app PRIVATE CL_TARGET_OPENCL_VERSION=120 CL_USE_DEPRECATED_OPENCL_1_2_APIS)
target_link_libraries(app PRIVATE fwvr::fwvr OpenCL::OpenCL)

# The README's C++ example, extracted by scripts/check-consumer.sh: it must build against the
# installed package with its one include, <fwvr/fwvr.hpp>. Built, not run (it reads head.nhdr).
if(FWVR_README_EXAMPLE)
  add_executable(readme_example ${FWVR_README_EXAMPLE})
  target_link_libraries(readme_example PRIVATE fwvr::fwvr)
endif()
