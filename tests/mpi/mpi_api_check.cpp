// fwvr/mpi.hpp through the library API, under `mpirun -np K mpi_api_check` (CTest, K = 1..3):
//  - render_views: every view is rendered by exactly one rank, under its global index, and its
//    image is byte-identical to rank 0's single-process render_many of the whole batch;
//  - spectrum_partition: FVR and every FWVR level rendered from a spectrum split over the ranks
//    equal the single-process images within 1e-6 relative L2 (the bound; each slice
//    point is computed by one rank with the single process's arithmetic and the others add
//    exact zeros, so in practice they are equal), the other ranks get 0 × 0 images, and the
//    batch entry points refuse the partitioned renderer;
//  - agree: a step that throws on the last rank only throws that rank's Error on every rank.
// Prints one line and exits 0 on success; a failed check exits 1.
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/mpi.hpp"
#include "fwvr/phantom.hpp"

namespace {
int fail(const std::string& what) {
  std::fprintf(stderr, "mpi_api_check: %s\n", what.c_str());
  MPI_Abort(MPI_COMM_WORLD, 1);
  return 1;
}
std::string bytes_of(const fwvr::ImageRef& image) {
  return std::string(reinterpret_cast<const char*>(image.pixels),
                     sizeof(float) * std::size_t(image.width) * std::size_t(image.height));
}
double relative_l2(const fwvr::Image& a, const fwvr::Image& b) {
  if (a.width != b.width || a.height != b.height) return INFINITY;
  double d = 0, n = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    d += double(a.pixels[i] - b.pixels[i]) * double(a.pixels[i] - b.pixels[i]);
    n += double(b.pixels[i]) * double(b.pixels[i]);
  }
  return std::sqrt(d / n);
}

// The spectrum split through the API; returns the number of images compared on rank 0.
int check_spectrum_split(fwvr::Device& device, const fwvr::Volume& volume, const std::vector<fwvr::View>& views,
                         int rank) {
  fwvr::SpectrumOptions split;
  split.partition = fwvr::mpi::spectrum_partition(MPI_COMM_WORLD);
  fwvr::FvrRenderer fvr(device, volume, split, fwvr::FftBackend::fftw);
  fwvr::FwvrRenderer fwvr_split(device, volume, split, {}, fwvr::FftBackend::fftw);
  std::optional<fwvr::FvrRenderer> fvr_whole;
  std::optional<fwvr::FwvrRenderer> fwvr_whole;
  if (rank == 0) {
    fvr_whole.emplace(device, volume, fwvr::SpectrumOptions{}, fwvr::FftBackend::fftw);
    fwvr_whole.emplace(device, volume, fwvr::SpectrumOptions{}, fwvr::WaveletOptions{}, fwvr::FftBackend::fftw);
  }
  const fwvr::ImageGeometry geometry = fvr.default_geometry();
  int compared = 0;
  auto compare = [&](const fwvr::Image& got, const fwvr::Image* want, const std::string& what) {
    if (rank != 0) {
      if (got.width != 0 || got.height != 0) fail(what + ": rank " + std::to_string(rank) + " got an image");
      return;
    }
    const double e = relative_l2(got, *want);
    if (!(e <= 1e-6)) fail(what + ": relative L2 " + std::to_string(e) + " against one process (bound 1e-6)");
    ++compared;
  };
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string name = "view " + std::to_string(i);
    fwvr::Image want;
    if (rank == 0) want = fvr_whole->render(views[i], geometry);
    compare(fvr.render(views[i], geometry), &want, "FVR " + name);
    fwvr_split.start(views[i], geometry);
    if (rank == 0) fwvr_whole->start(views[i], geometry);
    for (int level = fwvr_split.levels(); level >= 0; --level)
      for (bool native : {false, true}) {
        if (rank == 0) want = fwvr_whole->image(level, native);
        compare(fwvr_split.image(level, native), &want,
                "FWVR level " + std::to_string(level) + (native ? " native " : " ") + name);
      }
  }
  if (split.partition->parts > 1) try {
      fvr.render_many(views, geometry, [](std::size_t, const fwvr::ImageRef&, const fwvr::FrameTimes&) {});
      fail("render_many accepted a partitioned spectrum");
    } catch (const fwvr::Error& e) {
      if (e.kind() != fwvr::ErrorKind::Usage) fail(std::string("render_many: ") + e.what());
    }
  return compared;
}
}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  fwvr::Phantom phantom;
  fwvr::Volume volume;
  fwvr::parse_phantom_spec("phantom:gaussians:32", phantom, volume);
  fwvr::Device device = fwvr::Device::open();
  fwvr::FvrRenderer fvr(device, volume, {}, fwvr::FftBackend::fftw);
  const fwvr::ImageGeometry geometry = fvr.default_geometry();
  std::vector<fwvr::View> views;
  for (int i = 0; i < 7; ++i) views.push_back(fwvr::View::degrees(25.0 * i, 47.0 * i));
  // Each record: the global index (4 bytes) and the image's bytes.
  std::string mine;
  fwvr::mpi::render_views(MPI_COMM_WORLD, fvr, views, geometry,
                          [&](std::size_t i, const fwvr::ImageRef& image, const fwvr::FrameTimes&) {
                            const int index = int(i);
                            mine.append(reinterpret_cast<const char*>(&index), 4).append(bytes_of(image));
                          });
  const auto parts = fwvr::mpi::gather_strings(MPI_COMM_WORLD, mine);
  if (rank == 0) {
    std::vector<std::string> reference(views.size()), seen(views.size());
    fvr.render_many(views, geometry, [&](std::size_t i, const fwvr::ImageRef& image, const fwvr::FrameTimes&) {
      reference[i] = bytes_of(image);
    });
    const std::size_t record = 4 + reference[0].size();
    for (const auto& part : parts)
      for (std::size_t at = 0; at + record <= part.size(); at += record) {
        int index = -1;
        std::memcpy(&index, part.data() + at, 4);
        if (index < 0 || index >= int(views.size()) || !seen[std::size_t(index)].empty())
          return fail("view index " + std::to_string(index) + " out of range or rendered twice");
        seen[std::size_t(index)] = part.substr(at + 4, record - 4);
      }
    for (std::size_t i = 0; i < views.size(); ++i)
      if (seen[i] != reference[i]) return fail("view " + std::to_string(i) + " missing or not byte-identical");
  }
  const int compared = check_spectrum_split(device, volume, views, rank);
  try {
    fwvr::mpi::step(MPI_COMM_WORLD, [&] {
      if (rank == size - 1) fwvr::fail(fwvr::ErrorKind::Data, "bad input on the last rank");
    });
    return fail("a failed step did not throw");
  } catch (const fwvr::Error& e) {
    const std::string want = (size > 1 ? "rank " + std::to_string(size - 1) + ": " : "") + "bad input on the last rank";
    if (e.kind() != fwvr::ErrorKind::Data || e.what() != want) return fail(std::string("agree threw: ") + e.what());
  }
  if (rank == 0)
    std::printf(
        "mpi_api_check: %d ranks: 7 views byte-identical; spectrum split: %d FVR/FWVR images within 1e-6; "
        "agreement ok\n",
        size, compared);
  MPI_Finalize();
  return 0;
}
