#pragma once
// A long-lived CLI process under test (`fwvr serve`, `fwvr view`): started with its output
// captured to files, its port parsed from the line it prints once bound, its resident size
// read from /proc, and killed when the test ends.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "abuse_support.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"

namespace servertest {

// Under AddressSanitizer the CLI keeps freed blocks resident in ASan's quarantine (256 MiB by
// default) before reusing them: a soak's RSS bound is the same beyond that fixed allowance.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr std::size_t kSanitizerQuarantine = std::size_t(256) << 20;
#else
inline constexpr std::size_t kSanitizerQuarantine = 0;
#endif

class ServerProcess {
 public:
  ServerProcess(const std::vector<std::string>& args, const iotest::TempDir& dir, const std::string& name)
      : out_(dir.file(name + ".out")), err_(dir.file(name + ".err")), pid_(clitest::spawn_cli(args, out_, err_)) {}
  ~ServerProcess() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // The port of the first line matching `pattern` (one capture group), waiting up to
  // timeout_s (a cold PoCL kernel cache takes a while); 0 when it never came.
  int port(const std::string& pattern, double timeout_s = 120) {
    const std::regex re(pattern);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      std::smatch m;
      const std::string text = out();
      if (std::regex_search(text, m, re)) return std::stoi(m[1]);
      if (exited()) return 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return 0;
  }
  // Exit status, or -1 on a timeout / a signal.
  int wait(double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (waitpid(pid_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    exited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  bool exited() {
    if (exited_) return true;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) exited_ = true;
    return exited_;
  }
  std::size_t rss() const { return abusetest::rss_of(pid_); }  // VmRSS in bytes (0 once it has gone)
  void signal(int sig) { kill(pid_, sig); }
  std::string out() const { return iotest::read_bytes(out_); }
  std::string err() const { return iotest::read_bytes(err_); }

 private:
  std::string out_, err_;
  pid_t pid_ = 0;
  bool exited_ = false;
};

}  // namespace servertest
