#pragma once
// Small POSIX helpers shared by the server and the client (the sockets themselves are Asio's).
#include <string>

struct sockaddr;

namespace fwvr::net {

// Owns a file descriptor; closes it on destruction.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() { reset(); }
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept {
    if (this != &other) reset(other.release());
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;

  int get() const { return fd_; }
  explicit operator bool() const { return fd_ >= 0; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }
  void reset(int fd = -1);

 private:
  int fd_ = -1;
};

// "strerror(errno) (errno N)" for error messages.
std::string errno_text(int err);
// Sets O_NONBLOCK (and FD_CLOEXEC); throws Error(Other) naming what on failure.
void make_nonblocking(int fd, const char* what);
// Sets FD_CLOEXEC (Asio's sockets are left without it), so no child process inherits a connection.
void set_cloexec(int fd);
// "address:port" of a socket address (IPv4 or IPv6).
std::string address_text(const sockaddr* addr);
// Seconds on a monotonic clock.
double monotonic_seconds();

}  // namespace fwvr::net
