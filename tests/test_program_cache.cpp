// The kernel programs' binaries kept across processes (cl/program_cache.hpp): a device that
// finds a program's file builds it from the binary, and that program computes what the
// source build computes; a damaged or foreign file is refused, the program is built from
// source again and the file rewritten.
#include <catch2/catch.hpp>

#include <CL/cl.h>

#include <complex>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "base/crc32.hpp"
#include "cl/cl_handles.hpp"
#include "cl/device_state.hpp"
#include "fwvr/device.hpp"
#include "test_io_helpers.hpp"

using namespace fwvr;
namespace fs = std::filesystem;

namespace {
// XDG_CACHE_HOME pointed at a directory for the scope of the test.
class CacheHome {
 public:
  explicit CacheHome(const fs::path& dir) {
    const char* old = std::getenv("XDG_CACHE_HOME");
    had_ = old != nullptr;
    if (old) saved_ = old;
    ::setenv("XDG_CACHE_HOME", dir.string().c_str(), 1);
  }
  ~CacheHome() {
    if (had_)
      ::setenv("XDG_CACHE_HOME", saved_.c_str(), 1);
    else
      ::unsetenv("XDG_CACHE_HOME");
  }

 private:
  bool had_ = false;
  std::string saved_;
};

std::vector<fs::path> program_files(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir / "fwvr", ec))
    if (e.path().filename().string().rfind("program-spectrum_planes.cl-", 0) == 0) out.push_back(e.path());
  return out;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// expand_hermitian on a fresh device with `options`: the full M × M plane and the device.
std::vector<std::complex<float>> expand_on_new_device(const std::string& options,
                                                      const std::vector<std::complex<float>>& half, int m,
                                                      std::size_t* from_cache) {
  Device device = Device::open();
  detail::DeviceState& s = detail::state_of(device);
  cl::Kernel k = s.kernel("spectrum_planes.cl", options, "expand_hermitian");
  cl_int err = CL_SUCCESS;
  cl::Mem in(clCreateBuffer(s.context.get(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, half.size() * sizeof half[0],
                            const_cast<std::complex<float>*>(half.data()), &err));
  REQUIRE(err == CL_SUCCESS);
  std::vector<std::complex<float>> full(std::size_t(m) * m);
  cl::Mem out(clCreateBuffer(s.context.get(), CL_MEM_WRITE_ONLY, full.size() * sizeof full[0], nullptr, &err));
  REQUIRE(err == CL_SUCCESS);
  cl_mem a = in.get(), b = out.get();
  REQUIRE(clSetKernelArg(k.get(), 0, sizeof a, &a) == CL_SUCCESS);
  REQUIRE(clSetKernelArg(k.get(), 1, sizeof m, &m) == CL_SUCCESS);
  REQUIRE(clSetKernelArg(k.get(), 2, sizeof b, &b) == CL_SUCCESS);
  const std::size_t global[2] = {std::size_t(m), std::size_t(m)};
  REQUIRE(clEnqueueNDRangeKernel(s.queue.get(), k.get(), 2, nullptr, global, nullptr, 0, nullptr, nullptr) ==
          CL_SUCCESS);
  REQUIRE(clEnqueueReadBuffer(s.queue.get(), b, CL_TRUE, 0, full.size() * sizeof full[0], full.data(), 0, nullptr,
                              nullptr) == CL_SUCCESS);
  *from_cache = s.programs_from_cache();
  return full;
}
}  // namespace

TEST_CASE("kernel programs are rebuilt from their cached binaries, damaged or foreign files are refused",
          "[device][cache]") {
  // PoCL fixes its own cache directory ($XDG_CACHE_HOME/pocl) when it starts: start it first,
  // so it keeps the usual one and not this test's, which is removed after each section.
  (void)list_devices();
  iotest::TempDir dir;
  CacheHome home(dir.path());
  // A define no other test uses, so neither this process nor the file holds the program yet.
  // Made once per process: each section's run then finds PoCL's own cache warm.
  static const std::string options = "-DFWVR_PROGRAM_CACHE_TEST=" + std::to_string(std::random_device()() % 1000000);
  const int m = 8, mh = m / 2 + 1;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<std::complex<float>> half(std::size_t(m) * mh);
  for (auto& v : half) v = {u(rng), u(rng)};
  // The Hermitian expansion, written out: X[n][k] for k > M/2 is conj X[-n][M - k].
  std::vector<std::complex<float>> expected(std::size_t(m) * m);
  for (int n = 0; n < m; ++n)
    for (int k = 0; k < m; ++k)
      expected[std::size_t(n * m + k)] =
          k < mh ? half[std::size_t(n * mh + k)] : std::conj(half[std::size_t(((m - n) % m) * mh + (m - k))]);

  std::size_t from_cache = 99;
  CHECK(expand_on_new_device(options, half, m, &from_cache) == expected);
  CHECK(from_cache == 0);  // built from source, and its binary written
  const auto files = program_files(dir.path());
  REQUIRE(files.size() == 1);
  const std::string written = bytes_of(files[0]);
  REQUIRE(written.size() > 100);

  CHECK(expand_on_new_device(options, half, m, &from_cache) == expected);
  CHECK(from_cache == 1);  // a new device (another process, in effect) took the binary

  SECTION("a damaged file is refused and rewritten") {
    std::string damaged = written;
    damaged[damaged.size() / 2] ^= 0x20;  // the CRC no longer matches
    std::ofstream(files[0], std::ios::binary | std::ios::trunc) << damaged;
    CHECK(expand_on_new_device(options, half, m, &from_cache) == expected);
    CHECK(from_cache == 0);
    CHECK(bytes_of(files[0]) != damaged);
    CHECK(expand_on_new_device(options, half, m, &from_cache) == expected);
    CHECK(from_cache == 1);
  }
  SECTION("a truncated file is refused") {
    std::ofstream(files[0], std::ios::binary | std::ios::trunc) << written.substr(0, written.size() / 3);
    CHECK(expand_on_new_device(options, half, m, &from_cache) == expected);
    CHECK(from_cache == 0);
  }
  SECTION("another program's file under this name is refused") {
    // An intact file (its CRC made anew) whose key differs, as a hash collision or a renamed
    // file would give: the key is stored whole and compared, so the binary is not used.
    std::string foreign = written;
    const std::size_t at = foreign.find("FWVR_PROGRAM_CACHE_TEST");
    REQUIRE(at != std::string::npos);
    foreign[at] = 'X';
    const std::uint32_t crc = base::crc32_update(0, foreign.data(), foreign.size() - 4);
    std::memcpy(foreign.data() + foreign.size() - 4, &crc, 4);
    std::ofstream(files[0], std::ios::binary | std::ios::trunc) << foreign;
    CHECK(expand_on_new_device(options, half, m, &from_cache) == expected);
    CHECK(from_cache == 0);
  }
}
