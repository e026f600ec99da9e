#pragma once
// OpenCL's handle types without the OpenCL headers: these are the very types CL/cl.h calls
// cl_context, cl_device_id, cl_command_queue, cl_mem and cl_event, so an application passes
// its own handles straight in.
struct _cl_context;
struct _cl_device_id;
struct _cl_command_queue;
struct _cl_mem;
struct _cl_event;

namespace fwvr {
using ClContext = _cl_context*;
using ClDeviceId = _cl_device_id*;
using ClQueue = _cl_command_queue*;
using ClMem = _cl_mem*;
using ClEvent = _cl_event*;
}  // namespace fwvr
