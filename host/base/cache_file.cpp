
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

namespace fwvr::base {

namespace {

namespace fs = std::filesystem;

// The user's cache root: $XDG_CACHE_HOME, else ~/.cache ("" when neither is absolute).
std::string cache_root() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && xdg[0] == '/') return xdg;
  const char* home = std::getenv("HOME");
  if (home && home[0] == '/') return std::string(home) + "/.cache";
  return {};
}

// "" when a file can be created in `dir` (made first if missing), else why not.
std::string unwritable(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return ec.message();
  const std::string probe = dir + "/.probe-" + std::to_string(::getpid());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return std::strerror(errno);
  ::close(fd);
  ::unlink(probe.c_str());
  return {};
}

std::mutex& cache_mutex() {
  static std::mutex m;
  return m;
}

// One private directory per process (mode 0700, under $TMPDIR or /tmp), removed at exit;
// "" when even that cannot be made. Called with cache_mutex held.
const std::string& private_cache() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && tmp[0] == '/' ? tmp : "/tmp") + "/fwvr-cache-XXXXXX";
    if (!::mkdtemp(pattern.data())) return std::string();
    static std::string remove_at_exit;
    remove_at_exit = pattern;
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(remove_at_exit, ec);
    });
    return pattern;
  }();
  return dir;
}

// `dir` if it is writable, else the private cache (+ `sub`), with one warning line per
// process for all the caches that fall back. Called with cache_mutex held.
std::string usable_or_private(const std::string& dir, const std::string& sub) {
  static std::map<std::string, std::string> resolved;  // each directory is checked once
  if (auto it = resolved.find(dir); it != resolved.end()) return it->second;
  const std::string why = unwritable(dir);
  if (why.empty()) return resolved[dir] = dir;
  std::string fallback = private_cache();
  if (!fallback.empty()) {
    fallback += "/" + sub;
    std::error_code ec;
    fs::create_directories(fallback, ec);
  }
  static bool warned = false;
  if (!warned) {
    warned = true;
    std::fprintf(stderr, "fwvr: warning: cache directory %s is not writable (%s): %s\n", dir.c_str(), why.c_str(),
                 fallback.empty() ? "caching nothing" : "using a private temporary cache for this process");
  }
  return resolved[dir] = fallback;
}

}  // namespace

std::string cache_dir() {
  const std::string root = cache_root();
  if (root.empty()) return {};
  std::lock_guard lock(cache_mutex());
  return usable_or_private(root + "/fwvr", "fwvr");
}

void prepare_opencl_cache() {
  std::lock_guard lock(cache_mutex());
  static bool done = false;
  if (done) return;
  done = true;
  if (const char* set = std::getenv("POCL_CACHE_DIR"); set && *set) return;  // the user's choice
  const std::string root = cache_root();
  if (root.empty()) return;
  // PoCL's own default, named explicitly, or the private cache when it cannot be written:
  // PoCL fails to start without a writable kernel cache.
  const std::string dir = usable_or_private(root + "/pocl/kcache", "pocl");
  if (!dir.empty()) ::setenv("POCL_CACHE_DIR", dir.c_str(), 0);
}

std::string cache_file_name(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.') ? c : '_';
  return out;
}

std::string read_cache_file(const std::string& path, std::size_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) > max_bytes || ec) return {};
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return in ? s.str() : std::string();
}

void write_cache_file(const std::string& dir, const std::string& path, const std::string& bytes) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return;
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  std::FILE* fp = std::fopen(tmp.c_str(), "wb");
  if (!fp) return;
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), fp) == bytes.size();
  if (std::fclose(fp) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0) std::remove(tmp.c_str());
}

}  // namespace fwvr::base
