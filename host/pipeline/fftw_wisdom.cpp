#include "pipeline/fftw_wisdom.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

namespace fwvr::detail {
namespace {

std::atomic<int> g_planner{-1};  // -1: not read yet

// Bounds the first measurement of a problem; FFTW keeps the best plan found in time.
constexpr double kMeasureSeconds = 1.0;
constexpr std::size_t kMaxWisdomBytes = 1 << 20;

std::string sanitized(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.') ? c : '_';
  return out;
}

std::string read_small_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) > kMaxWisdomBytes || ec)
    return {};
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return in ? s.str() : std::string();
}

// Best effort: a temporary file renamed over the old one, so a reader never sees half a file.
void write_atomically(const std::string& dir, const std::string& path, const std::string& text) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return;
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  std::FILE* fp = std::fopen(tmp.c_str(), "wb");
  if (!fp) return;
  const bool ok = std::fwrite(text.data(), 1, text.size(), fp) == text.size();
  if (std::fclose(fp) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0) std::remove(tmp.c_str());
}

struct FreeString {
  void operator()(char* p) const { std::free(p); }
};

}  // namespace

FftwPlanner fftw_planner() {
  int p = g_planner.load();
  if (p < 0) {
    const char* env = std::getenv("FWVR_FFTW_PLANNER");
    p = env && std::strcmp(env, "estimate") == 0 ? int(FftwPlanner::estimate) : int(FftwPlanner::measure);
    g_planner.store(p);
  }
  return FftwPlanner(p);
}

void set_fftw_planner(FftwPlanner planner) { g_planner.store(int(planner)); }

std::string fftw_wisdom_dir() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && xdg[0] == '/') return std::string(xdg) + "/fwvr";
  const char* home = std::getenv("HOME");
  if (home && home[0] == '/') return std::string(home) + "/.cache/fwvr";
  return {};
}

fftwf_plan plan_with_wisdom(const std::string& key, unsigned extra_flags,
                            const std::function<fftwf_plan(unsigned flags)>& make, double* ms) {
  const auto t0 = std::chrono::steady_clock::now();
  auto done = [&](fftwf_plan p) {
    if (ms) *ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return p;
  };
  if (fftw_planner() == FftwPlanner::estimate) return done(make(FFTW_ESTIMATE | extra_flags));
  const std::string dir = fftw_wisdom_dir();
  const std::string path =
      dir.empty() ? std::string() : dir + "/" + sanitized(std::string(fftwf_version) + "-" + key) + ".wisdom";
  if (!path.empty()) {
    // Corrupt wisdom is refused by FFTW as a whole (nothing imported), so it costs a re-measure.
    const std::string text = read_small_file(path);
    if (!text.empty()) fftwf_import_wisdom_from_string(text.c_str());
  }
  if (fftwf_plan p = make(FFTW_MEASURE | FFTW_WISDOM_ONLY | extra_flags)) return done(p);
  fftwf_set_timelimit(kMeasureSeconds);
  fftwf_plan p = make(FFTW_MEASURE | extra_flags);
  fftwf_set_timelimit(FFTW_NO_TIMELIMIT);
  if (!p) return done(make(FFTW_ESTIMATE | extra_flags));
  if (!path.empty()) {
    std::unique_ptr<char, FreeString> text(fftwf_export_wisdom_to_string());
    if (text) write_atomically(dir, path, text.get());
  }
  return done(p);
}

}  // namespace fwvr::detail
