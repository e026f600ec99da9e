#include "cl/launch.hpp"

#include <string>

namespace fwvr::detail {

cl::Event enqueue_kernel(DeviceState& device, cl_kernel kernel, const char* name, Range2 global,
                         const std::size_t* local) {
  Range2 chosen{0, 0};
  if (!local) {
    chosen = table_local_size(device, kernel, name, global);
    if (chosen[0] > 0) local = chosen.data();
  }
  cl::Event done;
  cl_int err =
      clEnqueueNDRangeKernel(device.queue.get(), kernel, 2, nullptr, global.data(), local, 0, nullptr, done.out());
  if (err != CL_SUCCESS) cl::throw_cl_error("clEnqueueNDRangeKernel", err, name);
  return done;
}

double wait_ms(const cl::Event& event, const char* name) {
  cl_event e = event.get();
  cl_int err = clWaitForEvents(1, &e);
  if (err != CL_SUCCESS) cl::throw_cl_error("clWaitForEvents", err, name);
  return event_ms(e);
}

double run_kernel(DeviceState& device, cl_kernel kernel, const char* name, Range2 global, const std::size_t* local) {
  return wait_ms(enqueue_kernel(device, kernel, name, global, local), name);
}

}  // namespace fwvr::detail
