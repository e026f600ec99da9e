#pragma once
// Running the fwvr CLI as an adversary would, under resource limits: a child process with
// setrlimit on address space, CPU time and core files, a wall clock that kills it, and an
// RSS watchdog polling /proc/PID/status. The outcome says how it ended and what it printed.
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace abusetest {

// An AddressSanitizer build (of the tests and so of the CLI they spawn) reserves terabytes of
// shadow address space: RLIMIT_AS would kill it at start-up. There the RSS watchdog alone
// bounds memory.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kAddressSpaceLimit = false;
#else
inline constexpr bool kAddressSpaceLimit = true;
#endif

struct Limits {
  double wall_s = 30;                                 // killed after this
  std::size_t rss_bytes = std::size_t(1) << 30;       // killed above this resident size
  std::size_t address_space = std::size_t(24) << 30;  // RLIMIT_AS (PoCL reserves a lot of virtual memory)
  rlim_t cpu_s = 60;                                  // RLIMIT_CPU
};

struct Outcome {
  int exit_code = -1;  // -1 when it did not exit normally
  int signal = 0;      // the signal that ended it (crash, or our kill)
  bool timed_out = false;
  bool rss_exceeded = false;
  bool signalled = false;  // run_limited's trigger fired and sent its signal
  std::size_t peak_rss = 0;
  double seconds = 0;
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::size_t rss_of(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      std::size_t kb = 0;
      in >> kb;
      return kb * 1024;
    }
    in.ignore(1 << 16, '\n');
  }
  return 0;
}

// With a trigger: polled while the child runs; the first time it returns true the child is
// sent `trigger_signal` (an interrupt in the middle of a run, as a user's Ctrl-C).
inline Outcome run_limited(const std::vector<std::string>& args, const std::string& scratch, const Limits& limits = {},
                           const std::function<bool()>& trigger = {}, int trigger_signal = 0) {
  const std::string out_path = scratch + "/.stdout", err_path = scratch + "/.stderr";
  std::vector<std::string> store{FWVR_CLI};
  store.insert(store.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : store) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    // Child: limits, redirections, exec. Only async-signal-safe calls from here on.
    rlimit as{limits.address_space, limits.address_space}, cpu{limits.cpu_s, limits.cpu_s}, core{0, 0};
    if (kAddressSpaceLimit) setrlimit(RLIMIT_AS, &as);
    setrlimit(RLIMIT_CPU, &cpu);
    setrlimit(RLIMIT_CORE, &core);
    const int in = open("/dev/null", O_RDONLY);
    const int out = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(in, 0);
    dup2(out, 1);
    dup2(err, 2);
    execv(argv[0], argv.data());
    _exit(127);
  }
  Outcome o;
  int status = 0;
  for (;;) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    o.peak_rss = std::max(o.peak_rss, rss_of(pid));
    if (trigger && !o.signalled && trigger()) {
      kill(pid, trigger_signal);
      o.signalled = true;
    }
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!o.timed_out && !o.rss_exceeded && (t > limits.wall_s || o.peak_rss > limits.rss_bytes)) {
      (t > limits.wall_s ? o.timed_out : o.rss_exceeded) = true;
      kill(pid, SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (WIFEXITED(status)) o.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) o.signal = WTERMSIG(status);
  o.out = slurp(out_path);
  o.err = slurp(err_path);
  return o;
}

}  // namespace abusetest
