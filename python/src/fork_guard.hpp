#pragma once
// fork() and the library's runtimes. A forked child inherits the parent's memory but only the
// thread that called fork(): the OpenCL runtime's device threads (PoCL's pthread workers, a GPU
// driver's) and OpenMP's thread pool are gone, and waiting on them hangs for ever.
//  * OpenMP: the child runs the library's parallel loops on its forking thread alone (a
//    pthread_atfork handler sets omp_set_num_threads(1) there); threads the child starts later
//    get a fresh pool.
//  * OpenCL: a child of a process that had initialised OpenCL (devices(), a Device, a Renderer)
//    cannot use it; every fwvr entry point that would reaches require_opencl_usable, which raises
//    one DeviceError naming the 'spawn' start method instead of hanging. OpenCL offers no way to
//    re-initialise a platform in the same process (PoCL 3.1 hangs even after every context was
//    released), so a lazy re-initialisation in the child is not possible.
#include <string>

namespace fwvr::py {

void install_fork_handlers();
// This process is about to make OpenCL calls (call before the first one).
void note_opencl_use();
// Error(Device) when this process is a fork() child of the process that initialised OpenCL.
void require_opencl_usable(const std::string& what);

}  // namespace fwvr::py
