#include "io/atomic_file.hpp"

#include "fwvr/io.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "fwvr/error.hpp"

namespace fwvr::io {

void write_file_atomic(const std::string& path, std::initializer_list<std::string_view> parts) {
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  std::FILE* fp = std::fopen(tmp.c_str(), "wb");
  if (!fp) fail(ErrorKind::Other, path + ": cannot create output file: " + std::strerror(errno));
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
}  // namespace fwvr
