#include "pipeline/fftw_wisdom.hpp"

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "base/cache_file.hpp"

namespace fwvr::detail {
namespace {

std::atomic<int> g_planner{-1};  // -1: not read yet

// Bounds the first measurement of a problem; FFTW keeps the best plan found in time.
constexpr double kMeasureSeconds = 1.0;
constexpr std::size_t kMaxWisdomBytes = 1 << 20;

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

std::string fftw_wisdom_dir() { return base::cache_dir(); }

fftwf_plan plan_with_wisdom(const std::string& key, unsigned extra_flags,
                            const std::function<fftwf_plan(unsigned flags)>& make, double* ms) {
  const auto t0 = std::chrono::steady_clock::now();
  auto done = [&](fftwf_plan p) {
    if (ms) *ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return p;
  };
  if (fftw_planner() == FftwPlanner::estimate) return done(make(FFTW_ESTIMATE | extra_flags));
  const std::string dir = fftw_wisdom_dir();
  const std::string path = dir.empty()
                               ? std::string()
                               : dir + "/" + base::cache_file_name(std::string(fftwf_version) + "-" + key) + ".wisdom";
  if (!path.empty()) {
    // Corrupt wisdom is refused by FFTW as a whole (nothing imported), so it costs a re-measure.
    const std::string text = base::read_cache_file(path, kMaxWisdomBytes);
    if (!text.empty()) fftwf_import_wisdom_from_string(text.c_str());
  }
  if (fftwf_plan p = make(FFTW_MEASURE | FFTW_WISDOM_ONLY | extra_flags)) return done(p);
  fftwf_set_timelimit(kMeasureSeconds);
  fftwf_plan p = make(FFTW_MEASURE | extra_flags);
  fftwf_set_timelimit(FFTW_NO_TIMELIMIT);
  if (!p) return done(make(FFTW_ESTIMATE | extra_flags));
  if (!path.empty()) {
    std::unique_ptr<char, FreeString> text(fftwf_export_wisdom_to_string());
    if (text) base::write_cache_file(dir, path, text.get());
  }
  return done(p);
}

}  // namespace fwvr::detail
