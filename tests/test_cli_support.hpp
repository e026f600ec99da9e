#pragma once
// Starting the fwvr CLI from a test: no shell, so arguments reach it verbatim.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <png.h>
#include <signal.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "test_io_helpers.hpp"

extern char** environ;

namespace clitest {

// Starts FWVR_CLI with `args`: stdin from /dev/null, stdout and stderr to the given files.
// Returns the child's pid (the caller waits for it).
inline pid_t spawn_cli(const std::vector<std::string>& args, const std::string& out_path, const std::string& err_path) {
  std::vector<std::string> store{FWVR_CLI};
  store.insert(store.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : store) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(rc == 0);
  return pid;
}

inline std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

struct Result {
  int code = -1;   // exit status; -1 when killed by a signal or timed out
  int signal = 0;  // the signal that ended the process, if any
  bool timed_out = false;
  std::string out, err;
  std::string describe() const {
    std::string s = "exit " + std::to_string(code);
    if (signal) s += " (signal " + std::to_string(signal) + ")";
    if (timed_out) s += " (timed out)";
    return s + "\n--- stdout ---\n" + out + "--- stderr ---\n" + err;
  }
};

// Runs FWVR_CLI with args (no shell), stdin from /dev/null, stdout/stderr to files. The
// timeout is hang detection only (a cold PoCL kernel cache on a loaded machine is slow).
inline Result run_cli(const std::vector<std::string>& args, double timeout_s = 300) {
  iotest::TempDir capture;
  const std::string out_path = capture.file("stdout"), err_path = capture.file("stderr");
  const pid_t pid = clitest::spawn_cli(args, out_path, err_path);

  Result r;
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    REQUIRE(w == 0);
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!r.timed_out && WIFEXITED(status)) r.code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  r.out = read_file(out_path);
  r.err = read_file(err_path);
  return r;
}

// An 8-bit grey PNG as written by fwvr::write_png (libpng's simplified reader).
struct GreyPng {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;
};
inline GreyPng read_grey_png(const std::string& path) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  GreyPng out;
  if (!png_image_begin_read_from_file(&image, path.c_str())) {
    FAIL("cannot read PNG " << path << ": " << image.message);
  }
  image.format = PNG_FORMAT_GRAY;
  out.width = int(image.width);
  out.height = int(image.height);
  out.pixels.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.pixels.data(), 0, nullptr)) {
    png_image_free(&image);
    FAIL("cannot decode PNG " << path << ": " << image.message);
  }
  return out;
}

}  // namespace clitest
