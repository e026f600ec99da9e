#include "cl/cl_error.hpp"

#include "fwvr/error.hpp"

namespace fwvr::cl {

const char* error_name(cl_int code) {
  switch (code) {
#define FWVR_CL_CASE(x) \
  case x:               \
    return #x;
    FWVR_CL_CASE(CL_SUCCESS)
    FWVR_CL_CASE(CL_DEVICE_NOT_FOUND)
    FWVR_CL_CASE(CL_DEVICE_NOT_AVAILABLE) FWVR_CL_CASE(CL_COMPILER_NOT_AVAILABLE) FWVR_CL_CASE(
        CL_MEM_OBJECT_ALLOCATION_FAILURE) FWVR_CL_CASE(CL_OUT_OF_RESOURCES) FWVR_CL_CASE(CL_OUT_OF_HOST_MEMORY)
        FWVR_CL_CASE(CL_PROFILING_INFO_NOT_AVAILABLE) FWVR_CL_CASE(CL_MEM_COPY_OVERLAP) FWVR_CL_CASE(
            CL_IMAGE_FORMAT_MISMATCH) FWVR_CL_CASE(CL_IMAGE_FORMAT_NOT_SUPPORTED) FWVR_CL_CASE(CL_BUILD_PROGRAM_FAILURE)
            FWVR_CL_CASE(CL_MAP_FAILURE) FWVR_CL_CASE(CL_MISALIGNED_SUB_BUFFER_OFFSET) FWVR_CL_CASE(
                CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST) FWVR_CL_CASE(CL_COMPILE_PROGRAM_FAILURE)
                FWVR_CL_CASE(CL_LINKER_NOT_AVAILABLE) FWVR_CL_CASE(CL_LINK_PROGRAM_FAILURE) FWVR_CL_CASE(
                    CL_DEVICE_PARTITION_FAILED) FWVR_CL_CASE(CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
                    FWVR_CL_CASE(CL_INVALID_VALUE) FWVR_CL_CASE(CL_INVALID_DEVICE_TYPE) FWVR_CL_CASE(
                        CL_INVALID_PLATFORM) FWVR_CL_CASE(CL_INVALID_DEVICE) FWVR_CL_CASE(CL_INVALID_CONTEXT)
                        FWVR_CL_CASE(CL_INVALID_QUEUE_PROPERTIES) FWVR_CL_CASE(CL_INVALID_COMMAND_QUEUE) FWVR_CL_CASE(
                            CL_INVALID_HOST_PTR) FWVR_CL_CASE(CL_INVALID_MEM_OBJECT)
                            FWVR_CL_CASE(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR) FWVR_CL_CASE(
                                CL_INVALID_IMAGE_SIZE) FWVR_CL_CASE(CL_INVALID_SAMPLER) FWVR_CL_CASE(CL_INVALID_BINARY)
                                FWVR_CL_CASE(CL_INVALID_BUILD_OPTIONS) FWVR_CL_CASE(CL_INVALID_PROGRAM) FWVR_CL_CASE(
                                    CL_INVALID_PROGRAM_EXECUTABLE) FWVR_CL_CASE(CL_INVALID_KERNEL_NAME)
                                    FWVR_CL_CASE(CL_INVALID_KERNEL_DEFINITION) FWVR_CL_CASE(CL_INVALID_KERNEL)
                                        FWVR_CL_CASE(CL_INVALID_ARG_INDEX) FWVR_CL_CASE(CL_INVALID_ARG_VALUE)
                                            FWVR_CL_CASE(CL_INVALID_ARG_SIZE) FWVR_CL_CASE(CL_INVALID_KERNEL_ARGS)
                                                FWVR_CL_CASE(CL_INVALID_WORK_DIMENSION) FWVR_CL_CASE(
                                                    CL_INVALID_WORK_GROUP_SIZE) FWVR_CL_CASE(CL_INVALID_WORK_ITEM_SIZE)
                                                    FWVR_CL_CASE(CL_INVALID_GLOBAL_OFFSET) FWVR_CL_CASE(
                                                        CL_INVALID_EVENT_WAIT_LIST) FWVR_CL_CASE(CL_INVALID_EVENT)
                                                        FWVR_CL_CASE(CL_INVALID_OPERATION) FWVR_CL_CASE(
                                                            CL_INVALID_GL_OBJECT) FWVR_CL_CASE(CL_INVALID_BUFFER_SIZE)
                                                            FWVR_CL_CASE(CL_INVALID_MIP_LEVEL)
                                                                FWVR_CL_CASE(CL_INVALID_GLOBAL_WORK_SIZE)
                                                                    FWVR_CL_CASE(CL_INVALID_PROPERTY) FWVR_CL_CASE(
                                                                        CL_INVALID_IMAGE_DESCRIPTOR)
                                                                        FWVR_CL_CASE(CL_INVALID_COMPILER_OPTIONS)
                                                                            FWVR_CL_CASE(CL_INVALID_LINKER_OPTIONS)
                                                                                FWVR_CL_CASE(
                                                                                    CL_INVALID_DEVICE_PARTITION_COUNT)
#undef FWVR_CL_CASE
                                                                                    case -1001
        : return "CL_PLATFORM_NOT_FOUND_KHR";
    default:
      return "unknown OpenCL error";
  }
}

void throw_cl_error(const char* call, cl_int code, const std::string& detail) {
  std::string message =
      std::string("OpenCL: ") + call + " failed: " + error_name(code) + " (" + std::to_string(code) + ")";
  if (!detail.empty()) message += ": " + detail;
  throw Error(ErrorKind::Device, message);
}

}  // namespace fwvr::cl
