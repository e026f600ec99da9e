// fwvr/mpi.hpp through the library API, under `mpirun -np K mpi_api_check` (CTest, K = 1..3):
//  - render_views: every view is rendered by exactly one rank, under its global index, and its
//    image is byte-identical to rank 0's single-process render_many of the whole batch;
//  - agree: a step that throws on the last rank only throws that rank's Error on every rank.
// Prints one line and exits 0 on success; a failed check exits 1.
#include <mpi.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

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
  try {
    fwvr::mpi::step(MPI_COMM_WORLD, [&] {
      if (rank == size - 1) fwvr::fail(fwvr::ErrorKind::Data, "bad input on the last rank");
    });
    return fail("a failed step did not throw");
  } catch (const fwvr::Error& e) {
    const std::string want = (size > 1 ? "rank " + std::to_string(size - 1) + ": " : "") + "bad input on the last rank";
    if (e.kind() != fwvr::ErrorKind::Data || e.what() != want) return fail(std::string("agree threw: ") + e.what());
  }
  if (rank == 0) std::printf("mpi_api_check: %d ranks: 7 views byte-identical, agreement ok\n", size);
  MPI_Finalize();
  return 0;
}
