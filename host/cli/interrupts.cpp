#include "cli/interrupts.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <string>
#include <thread>

#include "cli/run_outputs.hpp"

namespace fwvr::cli {

void handle_interrupts() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread([set] {
    int sig = 0;
    while (sigwait(&set, &sig) != 0) {}
    const std::size_t removed = RunOutputs::discard_all_and_hold();
    std::string line = std::string("fwvr: interrupted by ") + (sig == SIGINT ? "SIGINT" : "SIGTERM");
    line += removed ? ": removed the " + std::to_string(removed) + " output files this run wrote\n"
                    : ": no output written\n";
    (void)!::write(STDERR_FILENO, line.data(), line.size());
    ::_exit(128 + sig);  // no destructors: other threads may be inside OpenCL or a write's lock
  }).detach();
}

}  // namespace fwvr::cli
