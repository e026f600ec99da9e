// A compact spectrum. Cropping (with the box centre's phase ramp) and per-axis
// padding leave images unchanged; int16 storage adds little error and the OpenCL kernel
// matches its C++ twin; the memory plan refuses impossible plans before allocating.
//
// The invariance tests use es8 (interpolation error ≈ 1e-8 per axis, measured-facts.md),
// so differences between two paddings or boxes are float rounding, far below 1e-5.
#include <catch2/catch.hpp>

#include <CL/cl.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"
#include "render/fvr_impl.hpp"
#include "test_support.hpp"

using namespace fwvr;
using namespace fwvr::detail;

namespace {

// Zeros except random content in the box [lo, hi) per axis (not centred).
Volume boxed_volume(std::array<std::size_t, 3> dims, std::array<std::size_t, 3> lo, std::array<std::size_t, 3> hi,
                    std::array<double, 3> spacing, unsigned seed) {
  Volume v;
  v.dims = dims;
  v.spacing = spacing;
  v.source = "boxed";
  v.voxels.assign(v.count(), 0.0f);
  std::mt19937 rng(seed);
  for (std::size_t k = lo[2]; k < hi[2]; ++k)
    for (std::size_t j = lo[1]; j < hi[1]; ++j)
      for (std::size_t i = lo[0]; i < hi[0]; ++i) v.at(i, j, k) = float(rng() % 1000) / 1000.0f + 0.1f;
  return v;
}

const View kViews[] = {View::degrees(90, 0), View::degrees(63, 27), View::degrees(12, 200), View::degrees(135, 301)};

struct EnvGuard {
  explicit EnvGuard(const char* value) { setenv("FWVR_MEMORY_LIMIT_MB", value, 1); }
  ~EnvGuard() { unsetenv("FWVR_MEMORY_LIMIT_MB"); }
};

}  // namespace

TEST_CASE("cropping to the content box keeps images unchanged (phase ramp of the box centre)", "[compact]") {
  Device& device = test::device();
  // Odd and even box sizes, an off-centre box, anisotropic spacing.
  Volume vol = boxed_volume({40, 36, 30}, {5, 14, 3}, {30, 33, 18}, {1.0, 1.25, 1.5}, 3);
  SpectrumOptions full;
  full.kernel = SpectrumKernel::es8;
  full.pad = 1.0;  // content reaches the box faces: 2× oversampling keeps es8's alias leak ≈ 1e-9
  SpectrumOptions crop = full;
  crop.crop = true;
  FvrRenderer a(device, vol, full, FftBackend::fftw);
  FvrRenderer b(device, vol, crop, FftBackend::fftw);
  const auto& g = b.spectrum();
  CHECK(g.box == std::array<std::size_t, 3>{25, 19, 15});
  CHECK(g.box_offset == std::array<std::size_t, 3>{5, 14, 3});
  CHECK(g.device_bytes() < a.spectrum().device_bytes() / 2);
  ImageGeometry geo = a.default_geometry();
  REQUIRE(b.default_geometry().width == geo.width);
  for (const View& v : kViews) {
    Image ia = a.render(v, geo), ib = b.render(v, geo);
    double e = rel_l2(ib, ia);
    INFO("view θ=" << v.theta << " φ=" << v.phi << " rel_l2 " << e);
    CHECK(e <= 1e-5);
  }
}

TEST_CASE("per-axis padding and cubic padding give the same images", "[compact]") {
  Device& device = test::device();
  Volume vol = boxed_volume({36, 28, 16}, {2, 3, 1}, {34, 26, 15}, {1.0, 1.2, 2.0}, 5);
  SpectrumOptions axis;
  axis.kernel = SpectrumKernel::es8;
  axis.pad = 1.0;
  SpectrumOptions cubic = axis;
  cubic.cubic_padding = true;
  FvrRenderer a(device, vol, axis, FftBackend::fftw);
  FvrRenderer b(device, vol, cubic, FftBackend::fftw);
  CHECK(a.spectrum().padded[2] < b.spectrum().padded[2]);
  CHECK(b.spectrum().padded[0] == b.spectrum().padded[2]);
  ImageGeometry geo = a.default_geometry();
  for (const View& v : kViews) {
    double e = rel_l2(b.render(v, geo), a.render(v, geo));
    INFO("view θ=" << v.theta << " φ=" << v.phi << " rel_l2 " << e);
    CHECK(e <= 1e-5);
  }
}

TEST_CASE("int16 spectrum: small added error, kernel equals its C++ twin", "[compact]") {
  Device& device = test::device();
  Phantom ph;
  Volume vol;
  REQUIRE(parse_phantom_spec("phantom:shepp-logan:48", ph, vol));
  SpectrumOptions f32;
  SpectrumOptions i16 = f32;
  i16.precision = Precision::int16;
  FvrRenderer a(device, vol, f32, FftBackend::fftw);
  FvrRenderer b(device, vol, i16, FftBackend::fftw);
  CHECK(b.spectrum().spectrum_bytes() * 2 == a.spectrum().spectrum_bytes());
  ImageGeometry geo = a.default_geometry();
  for (const View& v : kViews) {
    double e = rel_l2(b.render(v, geo), a.render(v, geo));
    INFO("view θ=" << v.theta << " φ=" << v.phi << " int16 vs float32 rel_l2 " << e);
    CHECK(e <= 1e-4);
  }
  // The OpenCL kernel against extract_slice_host on the same int16 spectrum.
  auto& state = fwvr::detail::state_of(device);
  auto& spec = fwvr::detail::impl_of(b).spectrum_;
  const auto& g = spec.geometry;
  SliceGrid grid{slice_grid_size(g, geo), geo};
  std::size_t count = std::size_t(grid.size / 2 + 1) * grid.size;
  auto out = create_buffer(state, CL_MEM_READ_WRITE, count * sizeof(cl_float2), "test slice");
  SliceExtractor extractor(state, spec);
  View view = View::degrees(63, 27);
  extractor.extract(view, grid, out.get());
  std::vector<std::complex<float>> dev(count), host(count);
  cl::check(clEnqueueReadBuffer(state.queue.get(), out.get(), CL_TRUE, 0, count * sizeof(cl_float2), dev.data(), 0,
                                nullptr, nullptr),
            "read");
  std::vector<std::int16_t> bins(g.bins() * 2);
  std::vector<float> scales(g.scale_blocks[0] * g.scale_blocks[1] * g.scale_blocks[2]);
  cl::check(clEnqueueReadBuffer(state.queue.get(), spec.buffer.get(), CL_TRUE, 0, bins.size() * 2, bins.data(), 0,
                                nullptr, nullptr),
            "read");
  cl::check(clEnqueueReadBuffer(state.queue.get(), spec.scales.get(), CL_TRUE, 0, scales.size() * 4, scales.data(), 0,
                                nullptr, nullptr),
            "read");
  extract_slice_host(bins.data(), scales.data(), g, spec.kernel, make_slice_tables(g, view, grid), grid.size,
                     host.data());
  double worst = 0, peak = 0;
  for (std::size_t i = 0; i < count; ++i) {
    worst = std::max(worst, double(std::abs(dev[i] - host[i])));
    peak = std::max(peak, double(std::abs(host[i])));
  }
  INFO("max |kernel - reference| / max|reference| = " << worst / peak);
  CHECK(worst <= 1e-5 * peak);
}

TEST_CASE("an impossible memory plan fails before allocating, naming sizes and an option", "[compact]") {
  Device& device = test::device();
  SECTION("absurd dimensions") {
    Volume huge;
    huge.dims = {200000, 200000, 100000};  // no voxels: the plan must refuse before touching them
    huge.source = "absurd";
    try {
      FvrRenderer r(device, huge, {}, FftBackend::fftw);
      FAIL("constructed an absurd plan");
    } catch (const Error& e) {
      INFO(e.what());
      CHECK((e.kind() == ErrorKind::Device || e.kind() == ErrorKind::Data));
      CHECK(std::string(e.what()).find("memory plan") != std::string::npos);
      CHECK(std::string(e.what()).find("GiB") != std::string::npos);
    }
  }
  SECTION("forced tiny limit; int16 named when it would fit") {
    Phantom ph;
    Volume vol;
    REQUIRE(parse_phantom_spec("phantom:gaussians:64", ph, vol));
    MemoryPlan f32 = plan_memory(vol, {}, {}, device.info());
    REQUIRE(f32.problem.empty());
    // A limit between the int16 and the float32 plan.
    std::size_t need16 = plan_memory(
                             vol,
                             [] {
                               SpectrumOptions o;
                               o.precision = Precision::int16;
                               return o;
                             }(),
                             {}, device.info())
                             .host_peak;
    double mb = double(need16 + f32.host_peak) / 2.0 / (1024.0 * 1024.0);
    REQUIRE(need16 < f32.host_peak);
    EnvGuard env(std::to_string(mb).c_str());
    try {
      FvrRenderer r(device, vol, {}, FftBackend::fftw);
      FAIL("constructed a plan over the limit");
    } catch (const Error& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find("SpectrumOptions::precision int16 would fit") != std::string::npos);
    }
    EnvGuard tiny("1");
    try {
      FvrRenderer r(device, vol, {}, FftBackend::fftw);
      FAIL("constructed a plan over a 1 MiB limit");
    } catch (const Error& e) {
      INFO(e.what());
      CHECK(e.kind() == ErrorKind::Device);
      CHECK(std::string(e.what()).find("max allocation") != std::string::npos);
    }
  }
  SECTION("the CLI exits 4 with one line") {
    std::string cmd =
        std::string("FWVR_MEMORY_LIMIT_MB=0.1 ") + FWVR_CLI +
        " render phantom:gaussians:32 --theta 90 --phi 0 -o /tmp/fwvr_compact_never.npy 2>&1; echo \"rc=$?\"";
    FILE* p = popen(cmd.c_str(), "r");
    REQUIRE(p);
    std::string text;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) text += buf;
    pclose(p);
    INFO(text);
    CHECK(text.find("rc=4") != std::string::npos);
    CHECK(text.find("memory plan") != std::string::npos);
  }
}
