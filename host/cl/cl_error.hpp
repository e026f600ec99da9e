#pragma once
// Turns OpenCL status codes into fwvr::Error(Device) naming the call and the code.
#include <CL/cl.h>

#include <string>

namespace fwvr::cl {

const char* error_name(cl_int code);
[[noreturn]] void throw_cl_error(const char* call, cl_int code, const std::string& detail = "");
inline void check(cl_int code, const char* call) {
  if (code != CL_SUCCESS) throw_cl_error(call, code);
}

}  // namespace fwvr::cl
