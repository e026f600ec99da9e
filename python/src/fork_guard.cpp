// fork_guard.hpp: the OpenCL owner's pid, and the OpenMP reset in forked children.
#include "fork_guard.hpp"

#include <omp.h>
#include <pthread.h>
#include <unistd.h>

#include <atomic>

#include "fwvr/error.hpp"

namespace fwvr::py {
namespace {

// The pid of the process whose OpenCL state this memory holds; 0 while none was made.
std::atomic<pid_t> g_opencl_pid{0};

void in_forked_child() {
  // The forking thread's OpenMP pool belongs to the parent: one thread here (see fork_guard.hpp).
  omp_set_num_threads(1);
}

}  // namespace

void install_fork_handlers() {
  static const int registered = pthread_atfork(nullptr, nullptr, in_forked_child);
  (void)registered;
}

void note_opencl_use() {
  pid_t none = 0;
  g_opencl_pid.compare_exchange_strong(none, getpid());
}

void require_opencl_usable(const std::string& what) {
  const pid_t owner = g_opencl_pid.load();
  if (owner == 0 || owner == getpid()) return;
  fail(ErrorKind::Device,
       what + ": this process was forked from process " + std::to_string(owner) +
           " after that one had initialised OpenCL, and OpenCL does not survive fork(): start workers with "
           "the 'spawn' (or 'forkserver') method, e.g. multiprocessing.get_context('spawn') or "
           "DataLoader(..., multiprocessing_context='spawn'); fwvr.Volume and fwvr.Renderer pickle to them");
}

}  // namespace fwvr::py
