#pragma once
// The one place kernels are launched: arguments set in order, the work-group size taken
// from the launch table (launch_table.cpp) unless the caller fixes it, and the event
// returned, so a caller may wait for it and read its time, or chain further work on the
// in-order queue without draining it.
#include <CL/cl.h>

#include <array>
#include <cstddef>

#include "cl/cl_error.hpp"
#include "cl/cl_handles.hpp"
#include "cl/device_state.hpp"

namespace fwvr::detail {

template <typename T>
void set_arg(cl_kernel k, cl_uint index, const T& value) {
  cl::check(clSetKernelArg(k, index, sizeof(T), &value), "clSetKernelArg");
}
// set_args(k, a, b, c): arguments 0, 1, 2 in order.
template <typename... Args>
void set_args(cl_kernel k, const Args&... args) {
  cl_uint i = 0;
  (set_arg(k, i++, args), ...);
}

using Range2 = std::array<std::size_t, 2>;

// The work-group for `name` over `global` on this device: {0, 0} leaves it to the runtime.
Range2 table_local_size(DeviceState& device, cl_kernel kernel, const char* name, Range2 global);

// Enqueues `kernel` (2-D) with `local` (or the launch table's choice when local is null).
cl::Event enqueue_kernel(DeviceState& device, cl_kernel kernel, const char* name, Range2 global,
                         const std::size_t* local = nullptr);
// Waits for `event`; its device milliseconds from the profiling queue.
double wait_ms(const cl::Event& event, const char* name);
// enqueue_kernel + wait_ms.
double run_kernel(DeviceState& device, cl_kernel kernel, const char* name, Range2 global,
                  const std::size_t* local = nullptr);

}  // namespace fwvr::detail
