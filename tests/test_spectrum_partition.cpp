// The spectrum split (fwvr/partition.hpp) without MPI: K threads, each a part with its own
// device and renderer, joined by an in-memory transport (std::barrier). Checks what the MPI
// tests check, in the suite that runs under ASan, UBSan and valgrind: part 0's FVR and FWVR
// images equal one process's bit for bit (every slice point is computed by one part with the
// single process's arithmetic; the others add exact zeros), the other parts return 0×0
// images, and a part that fails before the exchange makes every part fail with it.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <barrier>
#include <complex>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "fwvr/accuracy.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

// Parts exchange through each other's buffers between two barriers: the first publishes every
// part's pointers, the second keeps them alive until every part has copied what it reads.
class InMemoryTransport {
 public:
  explicit InMemoryTransport(int parts)
      : parts_(parts),
        sync_(parts),
        send_(std::size_t(parts)),
        counts_(std::size_t(parts)),
        failed_(std::size_t(parts)),
        slices_(std::size_t(parts)),
        reduced_(std::size_t(parts)) {}

  std::shared_ptr<const SpectrumPartition> part(int p) {
    auto partition = std::make_shared<SpectrumPartition>();
    partition->part = p;
    partition->parts = parts_;
    partition->all_to_all = [this, p](const std::complex<float>* send, const std::vector<std::size_t>& send_counts,
                                      std::complex<float>* recv, const std::vector<std::size_t>& recv_counts,
                                      bool failed) {
      send_[std::size_t(p)] = send;
      counts_[std::size_t(p)] = send_counts;
      failed_[std::size_t(p)] = failed;
      sync_.arrive_and_wait();
      bool any = false;
      for (int q = 0; q < parts_; ++q) any = any || failed_[std::size_t(q)];
      if (!any) {
        std::size_t at = 0;
        for (int q = 0; q < parts_; ++q) {
          // Part q's block for part p: after its blocks for parts 0 .. p-1.
          std::size_t from = 0;
          for (int r = 0; r < p; ++r) from += counts_[std::size_t(q)][std::size_t(r)];
          const std::size_t n = counts_[std::size_t(q)][std::size_t(p)];
          if (n != recv_counts[std::size_t(q)])
            mismatch_ = true;
          else
            std::memcpy(static_cast<void*>(recv + at), send_[std::size_t(q)] + from, n * sizeof(std::complex<float>));
          at += recv_counts[std::size_t(q)];
        }
      }
      sync_.arrive_and_wait();
      return !any;
    };
    partition->sum_to_root = [this, p](std::complex<float>* slice, std::size_t n) {
      slices_[std::size_t(p)] = slice;
      sync_.arrive_and_wait();
      if (p == 0)
        for (int q = 1; q < parts_; ++q)
          for (std::size_t i = 0; i < n; ++i) slice[i] += slices_[std::size_t(q)][i];
      sync_.arrive_and_wait();
    };
    partition->all_reduce = [this, p](double* values, std::size_t n, SpectrumPartition::Reduce op) {
      reduced_[std::size_t(p)] = values;
      sync_.arrive_and_wait();
      std::vector<double> result(values, values + n);
      for (int q = 0; q < parts_; ++q)
        for (std::size_t i = 0; i < n; ++i) {
          const double v = reduced_[std::size_t(q)][i];
          if (q == 0)
            result[i] = v;
          else if (op == SpectrumPartition::Reduce::sum)
            result[i] += v;
          else if (op == SpectrumPartition::Reduce::min)
            result[i] = std::min(result[i], v);
          else
            result[i] = std::max(result[i], v);
        }
      sync_.arrive_and_wait();  // every part has read every part's values
      std::copy(result.begin(), result.end(), values);
      ++reductions_;
    };
    return partition;
  }
  // Marks every part's partition as holding only its z-planes.
  std::shared_ptr<const SpectrumPartition> slab_part(int p) {
    auto partition = std::make_shared<SpectrumPartition>(*part(p));
    partition->slab_input = true;
    return partition;
  }
  bool mismatch() const { return mismatch_; }
  int reductions() const { return reductions_; }

 private:
  int parts_;
  std::barrier<> sync_;
  std::vector<const std::complex<float>*> send_;
  std::vector<std::vector<std::size_t>> counts_;
  std::vector<char> failed_;
  std::vector<std::complex<float>*> slices_;
  std::vector<double*> reduced_;
  bool mismatch_ = false;
  std::atomic<int> reductions_{0};
};

const std::vector<View>& split_views() {
  // θ = 90, SI (180, 270) and φ = 0 (transposed: lines per row along y) take the line path (a
  // part owns columns of lines along z, points of lines along y), the others extract_slice.
  static const std::vector<View> views{View::degrees(90, 0),   View::degrees(37, 123),  View::degrees(0, 0),
                                       View::degrees(61, 300), View::degrees(180, 270), View::degrees(30, 0)};
  return views;
}

// Per part: its FVR images and FWVR level images (views × levels), or its error.
struct PartResult {
  std::vector<Image> fvr, fwvr;
  std::string error;
  bool peer_failed = false;
};

// Each part's own device (context and queue, as a rank has), opened before the parts' threads
// start: a part that failed before its first collective would leave the others waiting, so
// whatever can fail per part alone is done first (test_device_open.cpp covers opening at once).
std::vector<Device> open_devices(int n) {
  std::vector<Device> devices;
  for (int i = 0; i < n; ++i) devices.push_back(Device::open());
  return devices;
}

PartResult run_part(Device& device, const Volume& volume, SpectrumOptions options,
                    std::shared_ptr<const SpectrumPartition> partition, int levels) {
  PartResult out;
  try {
    options.partition = std::move(partition);
    FvrRenderer fvr(device, volume, options, FftBackend::fftw);
    const ImageGeometry g = fvr.default_geometry();
    for (const View& v : split_views()) out.fvr.push_back(fvr.render(v, g));
    WaveletOptions w;
    w.levels = levels;
    FwvrRenderer fwvr(device, volume, options, w, FftBackend::fftw);
    for (const View& v : split_views()) {
      fwvr.start(v, g);
      for (int level = levels; level >= 0; --level) out.fwvr.push_back(fwvr.image(level, false));
    }
  } catch (const PartitionPeerFailed& e) {
    out.peer_failed = true;
    out.error = e.what();
  } catch (const std::exception& e) {
    out.error = e.what();
  }
  return out;
}

bool same_bits(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height &&
         std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("a spectrum split over 1-3 in-memory parts renders one process's images bit for bit", "[partition]") {
  const Volume volume = test::phantom_volume("phantom:shepp-logan:32");
  const int levels = 1;
  for (const char* precision : {"float32", "int16"}) {
    SpectrumOptions options;
    options.precision = parse_precision(precision);
    PartResult whole = run_part(test::device(), volume, options, nullptr, levels);
    REQUIRE(whole.error.empty());
    for (int parts : {2, 3}) {
      INFO(precision << ", " << parts << " parts");
      std::vector<Device> devices = open_devices(parts);
      InMemoryTransport transport(parts);
      std::vector<PartResult> results(static_cast<std::size_t>(parts));
      std::vector<std::thread> threads;
      for (int p = 0; p < parts; ++p)
        threads.emplace_back([&, p] {
          results[std::size_t(p)] = run_part(devices[std::size_t(p)], volume, options, transport.part(p), levels);
        });
      for (auto& t : threads) t.join();
      CHECK_FALSE(transport.mismatch());
      for (int p = 0; p < parts; ++p) REQUIRE(results[std::size_t(p)].error.empty());
      REQUIRE(results[0].fvr.size() == whole.fvr.size());
      REQUIRE(results[0].fwvr.size() == whole.fwvr.size());
      for (std::size_t i = 0; i < whole.fvr.size(); ++i) CHECK(same_bits(results[0].fvr[i], whole.fvr[i]));
      for (std::size_t i = 0; i < whole.fwvr.size(); ++i) CHECK(same_bits(results[0].fwvr[i], whole.fwvr[i]));
      for (int p = 1; p < parts; ++p) {
        for (const Image& im : results[std::size_t(p)].fvr) CHECK((im.width == 0 && im.height == 0));
        for (const Image& im : results[std::size_t(p)].fwvr) CHECK((im.width == 0 && im.height == 0));
      }
    }
  }
}

TEST_CASE("a part that fails before the exchange fails every part, at once", "[partition]") {
  const Volume volume = test::phantom_volume("phantom:shepp-logan:32");
  Volume bad = volume;
  bad.voxels[bad.voxels.size() / 2] = std::numeric_limits<float>::quiet_NaN();  // only part 1's copy
  std::vector<Device> devices = open_devices(2);
  InMemoryTransport transport(2);
  PartResult results[2];
  std::thread other([&] { results[1] = run_part(devices[1], bad, {}, transport.part(1), 1); });
  results[0] = run_part(devices[0], volume, {}, transport.part(0), 1);
  other.join();
  CHECK(results[0].peer_failed);
  CHECK_FALSE(results[1].peer_failed);
  CHECK(results[1].error.find("NaN") != std::string::npos);
}

TEST_CASE("slab inputs: parts holding only their z-planes render one process's images bit for bit", "[partition]") {
  // A phantom whose content leaves margins on every axis, so the crop box is smaller than the
  // volume and lies across the parts' planes; the tolerance planner's mass profile and the
  // crop box are then the parts' combined scans.
  Phantom phantom = gaussians_phantom(40.0);
  const std::array<std::size_t, 3> dims{36, 30, 40};
  const Volume whole = sample_phantom(phantom, dims, {1.0, 1.0, 1.0});
  SpectrumOptions options;
  options.crop = true;
  options.crop_threshold = 1e-3f;
  options.tolerance = 1e-3;
  options.plan_kernel = options.plan_pad = true;
  const AccuracyPlan plan_whole = plan_accuracy(whole, options, ImageGeometry{}, test::device().info());
  REQUIRE(plan_whole.box[2] < dims[2]);  // the crop box cuts across the parts' planes
  PartResult reference = run_part(test::device(), whole, options, nullptr, 1);
  REQUIRE(reference.error.empty());
  for (int parts : {2, 3}) {
    INFO(parts << " parts");
    std::vector<Device> devices = open_devices(parts);
    InMemoryTransport transport(parts);
    std::vector<Volume> slabs;
    for (int p = 0; p < parts; ++p) {
      const PlaneRange planes = part_planes(dims[2], p, parts);
      slabs.push_back(sample_phantom(phantom, dims, {1.0, 1.0, 1.0}, planes.begin, planes.end));
      REQUIRE(slabs.back().voxels.size() == dims[0] * dims[1] * planes.count());
    }
    std::vector<PartResult> results(static_cast<std::size_t>(parts));
    std::vector<AccuracyPlan> plans(static_cast<std::size_t>(parts));
    std::vector<std::thread> threads;
    for (int p = 0; p < parts; ++p)
      threads.emplace_back([&, p] {
        SpectrumOptions o = options;
        o.partition = transport.slab_part(p);
        plans[std::size_t(p)] =
            plan_accuracy(slabs[std::size_t(p)], o, ImageGeometry{}, devices[std::size_t(p)].info());
        results[std::size_t(p)] =
            run_part(devices[std::size_t(p)], slabs[std::size_t(p)], options, transport.slab_part(p), 1);
      });
    for (auto& t : threads) t.join();
    CHECK(transport.reductions() > 0);  // the scans were combined
    for (int p = 0; p < parts; ++p) {
      REQUIRE(results[std::size_t(p)].error.empty());
      // Every part planned what one process plans from the whole volume.
      CHECK(plans[std::size_t(p)].box == plan_whole.box);
      CHECK(plans[std::size_t(p)].padded == plan_whole.padded);
      CHECK(plans[std::size_t(p)].options.kernel == plan_whole.options.kernel);
      CHECK(plans[std::size_t(p)].predicted_error == Approx(plan_whole.predicted_error).epsilon(1e-12));
    }
    for (std::size_t i = 0; i < reference.fvr.size(); ++i) CHECK(same_bits(results[0].fvr[i], reference.fvr[i]));
    for (std::size_t i = 0; i < reference.fwvr.size(); ++i) CHECK(same_bits(results[0].fwvr[i], reference.fwvr[i]));
  }
}

TEST_CASE("slab inputs refuse what needs the whole volume, by name", "[partition]") {
  InMemoryTransport transport(2);
  Phantom phantom = gaussians_phantom(16.0);
  const Volume slab = sample_phantom(phantom, {16, 16, 16}, {1.0, 1.0, 1.0}, 0, 8);
  SpectrumOptions options;
  options.partition = transport.slab_part(0);
  options.taper_planes = 4;
  CHECK_THROWS_WITH(plan_spectrum(slab, options), Catch::Contains("taper") && Catch::Contains("slab"));
  options.taper_planes = 0;
  options.crop = true;
  const Volume wrong = sample_phantom(phantom, {16, 16, 16}, {1.0, 1.0, 1.0}, 0, 7);  // part 0 holds 0..8
  CHECK_THROWS_WITH(plan_spectrum(wrong, options), Catch::Contains("z-planes 0..8"));
}
