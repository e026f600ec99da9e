#include "io/atomic_file.hpp"

#include "fwvr/io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "fwvr/error.hpp"

namespace fwvr::io {

namespace {
const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}
}  // namespace

void check_output_path(const std::string& path) {
  // stat follows a symlink: a link to a device or FIFO is refused like the node itself. A
  // link to a regular file passes, and the rename below then replaces the link (not the
  // file it named) with the new file; a dangling link is replaced the same way.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return;  // nothing there (or unreachable: the create says why)
  if (!S_ISREG(st.st_mode))
    fail(ErrorKind::Usage,
         path + ": output exists and is " + kind_of(st.st_mode) + ", not a regular file; refusing to replace it");
}

void write_file_atomic(const std::string& path, std::initializer_list<std::string_view> parts) {
  static std::atomic<unsigned> counter{0};
  check_output_path(path);
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  // O_EXCL: the temporary name is never an existing file, FIFO or link someone placed there.
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  std::FILE* fp = fd < 0 ? nullptr : ::fdopen(fd, "wb");
  if (!fp) {
    const int err = errno;
    if (fd >= 0) {
      ::close(fd);
      ::unlink(tmp.c_str());
    }
    fail(ErrorKind::Other, path + ": cannot create output file: " + std::strerror(err));
  }
  bool ok = true;
  int err = 0;
  for (std::string_view p : parts) {
    if (!p.empty() && std::fwrite(p.data(), 1, p.size(), fp) != p.size()) {
      ok = false;
      err = errno;
      break;
    }
  }
  if (std::fflush(fp) != 0 && ok) {
    ok = false;
    err = errno;
  }
  if (std::fclose(fp) != 0 && ok) {
    ok = false;
    err = errno;
  }
  if (ok) {
    try {
      check_output_path(path);  // what appeared there meanwhile is not replaced either
    } catch (const Error&) {
      ::unlink(tmp.c_str());
      throw;
    }
  }
  if (ok && std::rename(tmp.c_str(), path.c_str()) != 0) {
    ok = false;
    err = errno;
  }
  if (!ok) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    fail(ErrorKind::Other, path + ": cannot write output file: " + std::strerror(err));
  }
}

}  // namespace fwvr::io

namespace fwvr {
void write_text_file(const std::string& path, const std::string& text) { io::write_file_atomic(path, {text}); }
void check_output_file(const std::string& path) { io::check_output_path(path); }
}  // namespace fwvr
