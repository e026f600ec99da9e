#pragma once
// This process's memory as Linux reports it (/proc/self/status): what an MPI rank's report
// states, so the spectrum split's per-rank share is measured, not modelled.
#include <cstddef>

namespace fwvr::cli {

// The value of `field` ("VmRSS", "VmHWM") in bytes; 0 where /proc is not there.
std::size_t proc_status_bytes(const char* field);

}  // namespace fwvr::cli
