// Measured FFTW plans from the wisdom cache: where the files go, that a render made from
// them matches the estimated plan's, and that a corrupt or unwritable cache changes nothing.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "pipeline/fftw_wisdom.hpp"
#include "test_io_helpers.hpp"
#include "test_support.hpp"

using namespace fwvr;
namespace fs = std::filesystem;

namespace {

// XDG_CACHE_HOME and the planner for one test, restored after (the device is opened first,
// so PoCL keeps its own cache directory).
struct PlannerScope {
  explicit PlannerScope(const std::string& cache) {
    test::device();
    if (const char* old = std::getenv("XDG_CACHE_HOME")) saved = old, had = true;
    ::setenv("XDG_CACHE_HOME", cache.c_str(), 1);
    detail::set_fftw_planner(detail::FftwPlanner::measure);
  }
  ~PlannerScope() {
    if (had)
      ::setenv("XDG_CACHE_HOME", saved.c_str(), 1);
    else
      ::unsetenv("XDG_CACHE_HOME");
    detail::set_fftw_planner(detail::FftwPlanner::estimate);
    // In-process wisdom would otherwise steer later estimated plans of the same sizes.
    fftwf_forget_wisdom();
  }
  std::string saved;
  bool had = false;
};

Image render_once(const Volume& volume) {
  FvrRenderer fvr(test::device(), volume, {}, FftBackend::fftw);
  return fvr.render(View::degrees(50, 20), fvr.default_geometry());
}

std::map<std::string, fs::file_time_type> stamps(const fs::path& dir) {
  std::map<std::string, fs::file_time_type> out;
  for (const auto& e : fs::directory_iterator(dir)) out[e.path().filename().string()] = e.last_write_time();
  return out;
}

std::size_t wisdom_files(const fs::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) n += e.path().extension() == ".wisdom";
  return n;
}

}  // namespace

TEST_CASE("measured FFTW plans are cached as wisdom and match estimated ones", "[fft][wisdom]") {
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:gaussians:24", phantom, volume));
  detail::set_fftw_planner(detail::FftwPlanner::estimate);
  const Image estimated = render_once(volume);
  fftwf_forget_wisdom();

  iotest::TempDir tmp;
  const fs::path cache = tmp.path() / "xdg";
  PlannerScope scope(cache.string());
  CHECK(detail::fftw_wisdom_dir() == (cache / "fwvr").string());
  const Image measured = render_once(volume);
  // One file per problem: the plane r2c, the column FFTs and the inverse c2r.
  CHECK(wisdom_files(cache / "fwvr") == 3);
  // Different FFT algorithms round differently: float32 transforms of a few hundred
  // points differ by ~log2(N)·2^-24 ≈ 1e-6 relative at most.
  CHECK(rel_l2(measured, estimated) < 1e-6);

  SECTION("a second process's plans come from the files") {
    fftwf_forget_wisdom();
    const auto before = stamps(cache / "fwvr");
    const Image again = render_once(volume);
    CHECK(rel_l2(again, estimated) < 1e-6);
    CHECK(wisdom_files(cache / "fwvr") == 3);
    CHECK(stamps(cache / "fwvr") == before);  // read, not measured and written again
  }
  SECTION("corrupt wisdom is ignored and replaced") {
    for (const auto& e : fs::directory_iterator(cache / "fwvr")) std::ofstream(e.path()) << "(fftw-3.3 garbage \x01";
    fftwf_forget_wisdom();
    CHECK(rel_l2(render_once(volume), estimated) < 1e-6);
  }
  SECTION("an unwritable cache (a file where the directory should be) never fails a render") {
    const fs::path blocked = tmp.path() / "blocked";
    std::ofstream(blocked) << "not a directory";
    ::setenv("XDG_CACHE_HOME", blocked.string().c_str(), 1);
    fftwf_forget_wisdom();
    CHECK(rel_l2(render_once(volume), estimated) < 1e-6);
    CHECK(fs::is_regular_file(blocked));
  }
}
