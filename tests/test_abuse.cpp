// The CLI under hostile input. A table of cases — extreme numbers in headers and
// options, special files where files are expected, headers that lie about their data,
// forged stack files with a valid CRC, a hostile stream server, multi-output commands that
// fail part-way — each run as a child process under resource limits (abuse_support.hpp).
// Each case asserts the contract of docs/contract.md: the expected exit code, exactly one line
// on stderr naming the problem, no output left behind, no crash, hang or memory blow-up.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <thread>

#include "abuse_support.hpp"
#include "base/bounded_read.hpp"
#include "base/crc32.hpp"
#include "dicom_bytes.hpp"
#include "fwvr/dicom.hpp"
#include "fwvr/io.hpp"
#include "fwvr/stream.hpp"
#include "test_cli_support.hpp"

namespace fs = std::filesystem;
using abusetest::Limits;
using abusetest::Outcome;

namespace {

struct Case {
  std::string name;
  std::vector<std::string> args;         // "@" is replaced by the scratch directory
  int code;                              // expected exit status
  std::vector<std::string> says;         // substrings of the one stderr line
  std::vector<std::string> absent = {};  // outputs (relative to @) that must not exist afterwards
};

// ---- fixture files ----
std::string float_bytes(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4);
}

// 16³, asymmetric (so a mirrored or mislabelled view differs), values ~1.
std::vector<float> small_volume(int n = 16) {
  std::vector<float> v(std::size_t(n) * n * n, 0.0f);
  for (int z = 2; z < n - 2; ++z)
    for (int y = 3; y < n / 2 - 1; ++y)
      for (int x = 2; x < n - 4; ++x) v[std::size_t(x + n * (y + n * z))] = 1.0f + 0.1f * float(x);
  for (int z = n / 2 + 1; z < n - 3; ++z)
    for (int y = n / 2; y < n - 2; ++y)
      for (int x = 5; x < 8; ++x) v[std::size_t(x + n * (y + n * z))] = 2.0f;
  return v;
}

void put(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

std::string nrrd_header(const std::string& fields, const std::string& sizes = "16 16 16") {
  return "NRRD0004\ntype: float\ndimension: 3\nsizes: " + sizes + "\nendian: little\nencoding: raw\n" + fields;
}

void nrrd(const fs::path& p, const std::string& fields, const std::string& payload) {
  put(p, nrrd_header(fields) + "\n" + payload);
}

void sparse(const fs::path& p, std::uint64_t bytes) {
  put(p, "");
  fs::resize_file(p, bytes);
}

// Stack header offsets (the field order of header_bytes in host/stack/stack_file.cpp).
constexpr std::size_t kOffDims = 16, kOffSpacing = 40, kOffPad = 96, kOffLevels = 154, kOffNtheta = 158, kOffNphi = 162,
                      kOffPoleRefine = 166, kOffHemisphere = 170, kOffSliceSize = 174, kOffCoefSize = 178,
                      kOffWidth = 182, kOffHeight = 186, kOffPixel = 190, kOffPayloadBytes = 202;

// A copy of `good` with `patch` applied and the CRC recomputed, as an adversary would.
void forge(const std::string& good, const fs::path& out, const std::function<void(std::string&)>& patch) {
  std::string s = good;
  patch(s);
  std::uint32_t header_size = 0;
  std::memcpy(&header_size, s.data() + 12, 4);
  std::uint32_t zero = 0;
  std::memcpy(s.data() + header_size - 4, &zero, 4);
  std::uint32_t crc = fwvr::base::crc32_update(0, s.data(), s.size());
  std::memcpy(s.data() + header_size - 4, &crc, 4);
  put(out, s);
}
template <typename T>
std::function<void(std::string&)> set(std::size_t offset, T value) {
  return [=](std::string& s) { std::memcpy(s.data() + offset, &value, sizeof value); };
}

// A one-shot server on 127.0.0.1: accepts one client, reads its request, sends `reply`
// (already framed), then closes. Returns the port; the thread is joined by the caller.
int hostile_server(std::thread& thread, std::string reply) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  REQUIRE(::listen(fd, 1) == 0);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  thread = std::thread([fd, reply = std::move(reply)] {
    const int c = ::accept(fd, nullptr, nullptr);
    if (c >= 0) {
      char buf[4096];
      (void)::recv(c, buf, sizeof buf, 0);
      (void)::send(c, reply.data(), reply.size(), MSG_NOSIGNAL);
      ::close(c);
    }
    ::close(fd);
  });
  return ntohs(a.sin_port);
}

std::string framed(const fwvr::stream::Bytes& m) {
  std::string out(4, '\0');
  const auto n = std::uint32_t(m.size());
  std::memcpy(out.data(), &n, 4);
  return out + std::string(m.begin(), m.end());
}

// A well-formed at-rest stream of one level (16 x 16 image, haar) whose coefficients are
// all `value`: header, C^1, D^1, End, framed. `patch` may alter each chunk's bytes before
// its CRC is recomputed (an adversary's valid-looking message).
std::string uniform_stream(fwvr::stream::Element element, float value, const std::string& wavelet = "haar",
                           const std::function<void(fwvr::stream::Bytes&)>& patch = {}) {
  using namespace fwvr::stream;
  StreamHeader h;
  h.id = 1;
  h.view = fwvr::View::degrees(90, 0);
  h.mode = Mode::at_rest;
  h.element = element;
  h.levels = 1;
  h.geometry = {16, 16, 1.0};
  h.slice_size = 16;
  h.chunk_count = 2;
  h.box = {16, 16, 16};
  h.wavelet = wavelet;
  std::string out = framed(encode(h));
  for (int c = 0; c < 2; ++c) {
    const int arrays = c == 0 ? 1 : 3, n = 8;
    std::vector<std::complex<float>> v(std::size_t(arrays) * n * (n / 2 + 1), {value, value});
    Bytes m = encode_chunk(1, c == 0 ? ChunkKind::approximation : ChunkKind::details, 1, n, element, 0, v.data());
    if (patch) {
      patch(m);
      const std::uint32_t crc = fwvr::base::crc32_update(0, m.data(), m.size() - 4);
      std::memcpy(m.data() + m.size() - 4, &crc, 4);
    }
    out += framed(m);
  }
  return out + framed(encode(End{1, 2}));
}

std::string replace_at(std::string s, const std::string& dir) {
  for (std::size_t p; (p = s.find('@')) != std::string::npos;) s.replace(p, 1, dir);
  return s;
}

void check_case(const Case& c, const std::string& dir, const Limits& limits = {}) {
  std::vector<std::string> args;
  for (const auto& a : c.args) args.push_back(replace_at(a, dir));
  const Outcome o = abusetest::run_limited(args, dir, limits);
  INFO("case: " << c.name << "\nstderr: " << o.err
                << "stdout tail: " << o.out.substr(o.out.size() > 400 ? o.out.size() - 400 : 0));
  INFO("exit " << o.exit_code << ", signal " << o.signal << ", " << o.seconds << " s, peak RSS " << (o.peak_rss >> 20)
               << " MiB");
  CHECK_FALSE(o.timed_out);
  CHECK_FALSE(o.rss_exceeded);
  CHECK(o.signal == 0);
  CHECK(o.exit_code == c.code);
  // Exactly one line, starting "fwvr: ", naming the problem; no control bytes in it.
  CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
  CHECK(o.err.rfind("fwvr: ", 0) == 0);
  CHECK(std::none_of(o.err.begin(), o.err.end(), [](char ch) { return ch != '\n' && (unsigned char)ch < 0x20; }));
  for (const auto& s : c.says) CHECK(o.err.find(replace_at(s, dir)) != std::string::npos);
  for (const auto& a : c.absent) CHECK_FALSE(fs::exists(replace_at(a, dir)));
  // Nothing stays behind that a failed write may have started.
  for (const auto& e : fs::recursive_directory_iterator(dir))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
}

struct Fixture {
  std::string dir;
  std::string good_stack;
  Fixture() {
    dir = (fs::temp_directory_path() / ("fwvr_abuse_" + std::to_string(::getpid()))).string();
    fs::remove_all(dir);
    fs::create_directories(dir);
    const fs::path d(dir);
    const std::string vol = float_bytes(small_volume());
    nrrd(d / "ok.nrrd", "spacings: 1 1 1.5\n", vol);
    // Extreme spacings (held-out magnitudes beyond the issue's examples included).
    const std::map<std::string, std::string> spacings = {{"s1e308", "1e308 1 1"},   {"s1em308", "1e-308 1 1"},
                                                         {"saniso", "1e-6 1e6 1"},  {"s1e100", "1e100 1e100 1e100"},
                                                         {"s1em100", "1e-100 1 1"}, {"s1e300", "1 1e300 1"},
                                                         {"s1em300", "1 1 1e-300"}, {"s1e7", "1e7 1 1"},
                                                         {"s1em7", "1 1e-7 1"},     {"sneg", "-1 1 1"},
                                                         {"sneg2", "1 1 -0.5"},     {"sdenorm", "4.9e-324 1 1"},
                                                         {"sinf", "inf 1 1"},       {"s10e-10", "1e-10 1 1"},
                                                         {"suneven", "1e-3 1e3 1"}};
    for (const auto& [name, s] : spacings) nrrd(d / (name + ".nrrd"), "spacings: " + s + "\n", vol);
    nrrd(d / "sdir.nrrd", "space: left-posterior-superior\nspace directions: (1e200,0,0) (0,1,0) (0,0,1)\n", vol);
    put(d / "sbig.mha",
        "ObjectType = Image\nNDims = 3\nDimSize = 16 16 16\nElementType = MET_FLOAT\nElementSpacing = 1e200 1 "
        "1\nElementDataFile = LOCAL\n" +
            vol);
    // Values that overflow the float32 spectrum.
    for (const auto& [name, value] :
         std::map<std::string, float>{{"v3e38", 3e38f}, {"vneg3e38", -3e38f}, {"v1e30", 1e30f}, {"v1e24", 1e24f}}) {
      auto v = small_volume();
      v[8 + 16 * (8 + 16 * 8)] = value;
      nrrd(d / (name + ".nrrd"), "spacings: 1 1 1\n", float_bytes(v));
    }
    // Headers that lie about their data.
    put(d / "long.nhdr", nrrd_header("data file: long.raw\n"));
    put(d / "long.raw", vol + std::string(vol.size() * 49, '\0'));
    put(d / "sparse.nhdr", nrrd_header("data file: sparse12g.raw\n"));
    sparse(d / "sparse12g.raw", std::uint64_t(12) << 30);
    nrrd(d / "attached_long.nrrd", "", vol + vol);
    nrrd(d / "attached_short.nrrd", "", vol.substr(0, 1000));
    put(d / "huge.nhdr", nrrd_header("data file: huge.raw\n", "1290 1290 1290"));
    sparse(d / "huge.raw", std::uint64_t(1290) * 1290 * 1290 * 4);
    put(d / "dirdata.nhdr", nrrd_header("data file: adir\n"));
    put(d / "zerodata.nhdr", nrrd_header("data file: /dev/zero\n"));
    fs::create_directories(d / "adir");
    fs::create_directories(d / "dir.nrrd");
    put(d / "longheader.nrrd", "NRRD0004\n" + std::string(std::size_t(3) << 20, '#'));
    {
      // zlib stream of the volume, with a CompressedDataSize that is wrong either way.
      std::string hdr =
          "ObjectType = Image\nNDims = 3\nDimSize = 16 16 16\nElementType = MET_FLOAT\nCompressedData = True\n";
      put(d / "cds_big.mhd", hdr + "CompressedDataSize = 99999999\nElementDataFile = cds.zraw\n");
      put(d / "cds_small.mhd", hdr + "CompressedDataSize = 10\nElementDataFile = cds.zraw\n");
      put(d / "cds.zraw", std::string("\x78\x9c\x63\x60\x00\x00\x00\x02\x00\x01", 10) + std::string(500, 'x'));
    }
    // .npy with more data than its shape.
    {
      std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (16, 16, 16), }";
      dict.append((64 - (10 + dict.size() + 1) % 64) % 64, ' ');
      dict += '\n';
      std::string h("\x93NUMPY\x01\x00", 8);
      h += char(dict.size() & 0xff);
      h += char(dict.size() >> 8);
      put(d / "long.npy", h + dict + vol + vol);
      put(d / "short.npy", h + dict + vol.substr(0, 64));
    }
    put(d / "vol.raw", vol);
    // Special files.
    ::mkfifo((d / "fifo").c_str(), 0644);
    ::mkfifo((d / "fifo.nrrd").c_str(), 0644);
    ::mkfifo((d / "fifo.fwvs").c_str(), 0644);
    fs::create_symlink("/dev/zero", d / "zero.nrrd");
    fs::create_symlink("/dev/urandom", d / "urandom.fwvs");
    fs::create_directories(d / "dir.fwvs");
    sparse(d / "sparse.fwvs", std::uint64_t(12) << 30);
    sparse(d / "sparse_views.txt", std::uint64_t(12) << 30);
    // Line-oriented inputs beyond their bounds.
    {
      std::string many;
      for (int i = 0; i < 100001; ++i) many += "90 0\n";
      put(d / "many_views.txt", many);
      put(d / "long_line.txt", "90 " + std::string(10000, '0') + "\n");
      put(d / "nul_views.txt", std::string("90 0\n\0\0\0\n", 10));
      put(d / "nan_views.txt", "90 0\nnan 0\n");
      put(d / "inf_views.txt", "90 inf\n");
      put(d / "good_views.txt", "90 0\n0 0\n45 30\n");
      put(d / "path_nan.txt", "90 0\n90 nan\n");
    }
    // Part-way failures: the second output's name is taken by a directory.
    fs::create_directories(d / "views_out/view_0001.npy");
    fs::create_directories(d / "prog/p_L0.png");
    fs::create_directories(d / "orbit_out/frame_0002.png");
    // Outputs that exist and are not regular files (private nodes, never /dev's).
    for (const std::string& ext : {".npy", ".fwvs", ".fwvrec"}) {
      ::mkfifo((d / ("out_fifo" + ext)).c_str(), 0644);
      ::mknod((d / ("out_chr" + ext)).c_str(), S_IFCHR | 0644, makedev(1, 3));  // /dev/null's numbers
      ::mknod((d / ("out_blk" + ext)).c_str(), S_IFBLK | 0644, makedev(7, 0));  // a loop device's
      fs::create_directories(d / ("out_dir" + ext));
      const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
      sockaddr_un a{};
      a.sun_family = AF_UNIX;
      std::snprintf(a.sun_path, sizeof a.sun_path, "%s", (d / ("out_sock" + ext)).c_str());
      ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
      ::close(fd);  // the socket file stays
    }
    ::mkfifo((d / "fifo_dir").c_str(), 0644);
    // DICOM series (dicom_bytes.hpp) with one forged slice each.
    if (fwvr::dicom_supported()) {
      using dicomtest::File;
      using dicomtest::Slice;
      auto series = [&](const std::string& name, const dicomtest::SliceEdit& edit, const dicomtest::FilePatch& patch) {
        fs::create_directories(d / name);
        dicomtest::write_series((d / name).string(), 3, edit, patch);
      };
      const std::uint32_t kPrivate = dicomtest::tag(0x0009, 0x1001), kPixels = dicomtest::tag(0x7FE0, 0x0010);
      series("dcm_ok", {}, {});
      // Valid for fwvr but not quite for GDCM, which warns (several lines) on reading it.
      series("dcm_no_group_length", {}, [](int, File& f) {
        const std::size_t at = f.header_at.at(dicomtest::tag(0x0002, 0x0000));
        f.bytes.erase(at, 12);  // (0002,0000) UL, its 4-byte value
      });
      series("dcm_bits12",
             [](int k, Slice& sl) {
               if (k == 1) sl.bits_allocated = 12, sl.bits_stored = 12, sl.high_bit = 11;
             },
             {});
      series("dcm_bits32",
             [](int k, Slice& sl) {
               if (k == 1) sl.bits_allocated = 32;
             },
             {});
      series("dcm_bits64",
             [](int k, Slice& sl) {
               if (k == 1) sl.bits_allocated = 64;
             },
             {});
      series("dcm_cut300", {}, [](int k, File& f) {
        if (k == 1) f.bytes.resize(300);
      });
      series("dcm_cut60", {}, [=](int k, File& f) {
        if (k == 1) f.bytes.resize(f.header_at.at(kPixels) + 12 + 76);
      });
      series(
          "dcm_private_huge",
          [=](int k, Slice& sl) {
            if (k == 1) sl.extra.push_back({kPrivate, "OB", "abcd"});
          },
          [=](int k, File& f) {
            if (k == 1) f.set_length(kPrivate, 0xFFFFFFF0u);
          });
      series(
          "dcm_private_undefined",
          [=](int k, Slice& sl) {
            if (k == 1) sl.extra.push_back({kPrivate, "OB", "abcd"});
          },
          [=](int k, File& f) {
            if (k == 1) f.set_length(kPrivate, 0xFFFFFFFFu);
          });
    }
    // The good stack and its forgeries (CRC recomputed every time).
    nrrd(d / "asym.nrrd", "spacings: 1 1 1.5\n", vol);
    const Outcome built =
        abusetest::run_limited({"precompute", (d / "asym.nrrd").string(), "-o", (d / "good.fwvs").string(), "--dtheta",
                                "30", "--dphi", "90", "--pole-refine", "1"},
                               dir);
    REQUIRE(built.exit_code == 0);
    good_stack = abusetest::slurp((d / "good.fwvs").string());
    std::uint32_t header_size = 0;
    std::memcpy(&header_size, good_stack.data() + 12, 4);
    const std::size_t payload = header_size;
    const std::vector<std::pair<std::string, std::function<void(std::string&)>>> forged = {
        {"hemi1", set<std::int32_t>(kOffHemisphere, 1)},
        {"hemi2", set<std::int32_t>(kOffHemisphere, 2)},
        {"wneg", set<std::int32_t>(kOffWidth, -64)},
        {"w0", set<std::int32_t>(kOffWidth, 0)},
        {"hbig", set<std::int32_t>(kOffHeight, 99999)},
        {"p0", set<double>(kOffPixel, 0.0)},
        {"pneg", set<double>(kOffPixel, -1.0)},
        {"pnan", set<double>(kOffPixel, std::nan(""))},
        {"ptiny", set<double>(kOffPixel, 1e-30)},
        {"ntheta_even", set<std::int32_t>(kOffNtheta, 6)},
        {"ntheta_neg", set<std::int32_t>(kOffNtheta, -7)},
        {"nphi0", set<std::int32_t>(kOffNphi, 0)},
        {"levels0", set<std::int32_t>(kOffLevels, 0)},
        {"levels99", set<std::int32_t>(kOffLevels, 99)},
        {"coef", set<std::int32_t>(kOffCoefSize, 13)},
        {"slice_big", set<std::int32_t>(kOffSliceSize, 1 << 30)},
        {"pole0", set<std::int32_t>(kOffPoleRefine, 0)},
        {"padnan", set<double>(kOffPad, std::nan(""))},
        {"spacing_big", set<double>(kOffSpacing, 1e300)},
        {"dims0", set<std::uint64_t>(kOffDims, 0)},
        {"payload_lie", set<std::uint64_t>(kOffPayloadBytes, std::uint64_t(1) << 40)},
        {"nan_payload", set<float>(payload + 24, std::numeric_limits<float>::quiet_NaN())},
        {"inf_payload", set<float>(payload + 8, std::numeric_limits<float>::infinity())},
    };
    for (const auto& [name, patch] : forged) forge(good_stack, d / (name + ".fwvs"), patch);
  }
  ~Fixture() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

std::vector<Case> cases() {
  auto r = [](const std::string& vol, std::vector<std::string> extra = {}) {
    std::vector<std::string> a = {"render", "@/" + vol, "--theta", "30", "--phi", "10", "-o", "@/out.npy"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  auto to = [](const std::string& out) {
    return std::vector<std::string>{"render", "@/ok.nrrd", "--theta", "30", "--phi", "10", "-o", out};
  };
  auto interp = [](const std::string& stack) {
    return std::vector<std::string>{"render",  "@/asym.nrrd", "--method", "interp", "--stack", "@/" + stack,
                                    "--theta", "30",          "--phi",    "0",      "-o",      "@/out.npy"};
  };
  std::vector<Case> t = {
      // 1. Extreme numbers in headers: refused from the header, naming the file and the spacing.
      {"spacing 1e308", {"info", "@/s1e308.nrrd"}, 3, {"s1e308.nrrd", "spacing 1e+308"}},
      {"spacing 1e-308", {"info", "@/s1em308.nrrd"}, 3, {"s1em308.nrrd", "spacing"}},
      {"spacing 1e-6 1e6 1 (was an endless loop)", {"info", "@/saniso.nrrd"}, 3, {"saniso.nrrd", "too uneven"}},
      {"spacing 1e-3 1e3 1", r("suneven.nrrd"), 3, {"suneven.nrrd", "too uneven"}, {"@/out.npy"}},
      {"spacing 1e100 render", r("s1e100.nrrd"), 3, {"s1e100.nrrd", "spacing"}, {"@/out.npy"}},
      {"spacing 1e-100 render", r("s1em100.nrrd"), 3, {"s1em100.nrrd"}, {"@/out.npy"}},
      {"spacing 1e300", r("s1e300.nrrd"), 3, {"s1e300.nrrd"}, {"@/out.npy"}},
      {"spacing 1e-300", r("s1em300.nrrd"), 3, {"s1em300.nrrd"}, {"@/out.npy"}},
      {"spacing 1e7", r("s1e7.nrrd"), 3, {"s1e7.nrrd"}, {"@/out.npy"}},
      {"spacing 1e-7", r("s1em7.nrrd"), 3, {"s1em7.nrrd"}, {"@/out.npy"}},
      {"spacing 1e-10 (was 10 s)", {"info", "@/s10e-10.nrrd"}, 3, {"s10e-10.nrrd"}},
      {"spacing denormal", {"info", "@/sdenorm.nrrd"}, 3, {"sdenorm.nrrd"}},
      {"spacing inf", {"info", "@/sinf.nrrd"}, 3, {"sinf.nrrd", "spacings"}},
      {"negative spacing", {"info", "@/sneg.nrrd"}, 3, {"sneg.nrrd", "negative"}},
      {"negative spacing z", r("sneg2.nrrd"), 3, {"sneg2.nrrd", "negative"}, {"@/out.npy"}},
      {"space directions 1e200", {"info", "@/sdir.nrrd"}, 3, {"sdir.nrrd", "space directions"}},
      {"MetaImage ElementSpacing 1e200", {"info", "@/sbig.mha"}, 3, {"sbig.mha", "spacing"}},
      {"raw --spacing 1e-30",
       {"info", "@/vol.raw", "--dims", "16,16,16", "--type", "float", "--spacing", "1e-30,1,1"},
       2,
       {"--spacing"}},
      // Voxel values that overflow the spectrum.
      {"voxel 3e38", r("v3e38.nrrd"), 3, {"v3e38.nrrd", "overflow"}, {"@/out.npy"}},
      {"voxel -3e38 (--values none)",
       r("vneg3e38.nrrd", {"--values", "none"}),
       3,
       {"vneg3e38.nrrd", "overflow"},
       {"@/out.npy"}},
      {"voxel 1e30", r("v1e30.nrrd"), 3, {"v1e30.nrrd", "overflow"}, {"@/out.npy"}},
      {"voxel 1e24 fwvr", r("v1e24.nrrd", {"--method", "fwvr"}), 3, {"v1e24.nrrd", "overflow"}, {"@/out.npy"}},
      {"voxel 3e38 raycast", r("v3e38.nrrd", {"--method", "raycast"}), 3, {"overflow"}, {"@/out.npy"}},
      // Extreme numbers in options.
      {"--pixel 1e-30", r("ok.nrrd", {"--pixel", "1e-30"}), 2, {"--pixel"}, {"@/out.npy"}},
      {"--pixel 1e-30 with --size",
       r("ok.nrrd", {"--pixel", "1e-30", "--size", "64"}),
       2,
       {"--pixel", "slice grid"},
       {"@/out.npy"}},
      {"--pixel 1e-300", r("ok.nrrd", {"--pixel", "1e-300", "--size", "8x8"}), 2, {"--pixel"}, {"@/out.npy"}},
      {"--pixel nan", r("ok.nrrd", {"--pixel", "nan"}), 2, {"--pixel"}, {"@/out.npy"}},
      {"--pixel -1", r("ok.nrrd", {"--pixel", "-1"}), 2, {"--pixel"}, {"@/out.npy"}},
      {"--pixel 0", r("ok.nrrd", {"--pixel", "0"}), 2, {"--pixel"}, {"@/out.npy"}},
      {"--size 64x", r("ok.nrrd", {"--size", "64x"}), 2, {"--size '64x'"}, {"@/out.npy"}},
      {"--size x64", r("ok.nrrd", {"--size", "x64"}), 2, {"--size"}, {"@/out.npy"}},
      {"--size 64x64x64", r("ok.nrrd", {"--size", "64x64x64"}), 2, {"--size"}, {"@/out.npy"}},
      {"--size 0", r("ok.nrrd", {"--size", "0"}), 2, {"--size"}, {"@/out.npy"}},
      {"--size 99999", r("ok.nrrd", {"--size", "99999"}), 2, {"--size"}, {"@/out.npy"}},
      {"--size 1e300", r("ok.nrrd", {"--size", "1e300"}), 2, {"--size"}, {"@/out.npy"}},
      {"--pad nan", r("ok.nrrd", {"--pad", "nan"}), 2, {"--pad"}, {"@/out.npy"}},
      {"--pad 1e300", r("ok.nrrd", {"--pad", "1e300"}), 2, {"--pad"}, {"@/out.npy"}},
      {"--theta nan",
       {"render", "@/ok.nrrd", "--theta", "nan", "--phi", "0", "-o", "@/out.npy"},
       2,
       {"--theta"},
       {"@/out.npy"}},
      {"--theta 1e300",
       {"render", "@/ok.nrrd", "--theta", "1e300", "--phi", "0", "-o", "@/out.npy"},
       2,
       {"--theta"},
       {"@/out.npy"}},
      {"--phi inf",
       {"render", "@/ok.nrrd", "--theta", "0", "--phi", "inf", "-o", "@/out.npy"},
       2,
       {"--phi"},
       {"@/out.npy"}},
      {"--phi 1e300",
       {"render", "@/ok.nrrd", "--theta", "0", "--phi", "1e300", "-o", "@/out.npy"},
       2,
       {"--phi"},
       {"@/out.npy"}},
      {"progressive --theta nan",
       {"progressive", "@/ok.nrrd", "--theta", "nan", "--phi", "0", "-o", "@/pp"},
       2,
       {"--theta"},
       {"@/pp_L0.png"}},
      {"raycast --step 1e-30", r("ok.nrrd", {"--method", "raycast", "--step", "1e-30"}), 2, {"--step"}, {"@/out.npy"}},
      {"raycast --step 1e300", r("ok.nrrd", {"--method", "raycast", "--step", "1e300"}), 2, {"--step"}, {"@/out.npy"}},
      {"--levels 99", r("ok.nrrd", {"--method", "fwvr", "--levels", "99"}), 2, {"--levels"}, {"@/out.npy"}},
      {"orbit --phi-step 1e-9",
       {"orbit", "@/asym.nrrd", "-o", "@/orb", "--phi-step", "1e-9"},
       2,
       {"--phi-step"},
       {"@/orb"}},
      {"orbit --phi-to 1e300",
       {"orbit", "@/asym.nrrd", "-o", "@/orb", "--phi-to", "1e300"},
       2,
       {"--phi-to"},
       {"@/orb"}},
      {"orbit --theta nan", {"orbit", "@/asym.nrrd", "-o", "@/orb", "--theta", "nan"}, 2, {"--theta"}, {"@/orb"}},
      {"orbit --phi-step 0", {"orbit", "@/asym.nrrd", "-o", "@/orb", "--phi-step", "0"}, 2, {"--phi-step"}, {"@/orb"}},
      {"orbit --phi-step nan",
       {"orbit", "@/asym.nrrd", "-o", "@/orb", "--phi-step", "nan"},
       2,
       {"--phi-step"},
       {"@/orb"}},
      {"orbit --phi-from -inf",
       {"orbit", "@/asym.nrrd", "-o", "@/orb", "--phi-from", "-inf"},
       2,
       {"--phi-from"},
       {"@/orb"}},
      {"orbit path with nan",
       {"orbit", "@/asym.nrrd", "-o", "@/orb", "--path", "@/path_nan.txt"},
       3,
       {"path_nan.txt:2"},
       {"@/orb"}},
      {"precompute --dtheta 1e-300",
       {"precompute", "@/ok.nrrd", "-o", "@/x.fwvs", "--dtheta", "1e-300"},
       2,
       {"--dtheta"},
       {"@/x.fwvs"}},
      {"precompute --dphi nan",
       {"precompute", "@/ok.nrrd", "-o", "@/x.fwvs", "--dphi", "nan"},
       2,
       {"--dphi"},
       {"@/x.fwvs"}},
      {"render --plan-views 0",
       {"render", "@/ok.nrrd", "--theta", "90", "--phi", "0", "--plan-views", "0", "-o", "@/pv.npy"},
       2,
       {"--plan-views"},
       {"@/pv.npy"}},
      {"render --plan-views nan",
       {"render", "@/ok.nrrd", "--theta", "90", "--phi", "0", "--plan-views", "nan", "-o", "@/pv.npy"},
       2,
       {"--plan-views"},
       {"@/pv.npy"}},
      {"render --split bogus",
       {"render", "@/ok.nrrd", "--theta", "90", "--phi", "0", "--split", "bogus", "-o", "@/sp.npy"},
       2,
       {"--split bogus", "views or spectrum"},
       {"@/sp.npy"}},
      {"render --split spectrum --method raycast",
       {"render", "@/ok.nrrd", "--theta", "90", "--phi", "0", "--split", "spectrum", "--method", "raycast", "-o",
        "@/sp.npy"},
       2,
       {"--split spectrum", "fvr or fwvr"},
       {"@/sp.npy"}},
      {"serve --max-image 0", {"serve", "@/ok.nrrd", "--port", "0", "--max-image", "0"}, 2, {"--max-image"}},
      {"serve --max-image -5", {"serve", "@/ok.nrrd", "--port", "0", "--max-image", "-5"}, 2, {"--max-image"}},
      // 2. Special files and bounded reads.
      {"volume /dev/zero",
       {"info", "/dev/zero", "--dims", "16,16,16", "--type", "float"},
       3,
       {"/dev/zero", "not a regular file"}},
      {"volume symlink to /dev/zero", {"info", "@/zero.nrrd"}, 3, {"zero.nrrd", "not a regular file"}},
      {"volume FIFO", {"info", "@/fifo.nrrd"}, 3, {"fifo.nrrd", "not a regular file"}},
      {"volume directory", {"info", "@/dir.nrrd"}, 3, {"dir.nrrd", "a directory"}},
      {"volume missing", {"info", "@/missing.nrrd"}, 3, {"missing.nrrd"}},
      {"raw 12 GiB sparse",
       {"info", "@/sparse12g.raw", "--dims", "16,16,16", "--type", "float"},
       3,
       {"sparse12g.raw", "too much data"}},
      {"detached data 12 GiB sparse", r("sparse.nhdr"), 3, {"sparse12g.raw", "too much data"}, {"@/out.npy"}},
      {"detached data 50x longer", r("long.nhdr"), 3, {"long.raw", "too much data"}, {"@/out.npy"}},
      {"detached data a directory", {"info", "@/dirdata.nhdr"}, 3, {"adir", "data file"}},
      {"detached data /dev/zero", {"info", "@/zerodata.nhdr"}, 3, {"/dev/zero", "not a regular file"}},
      {"attached data too long", {"info", "@/attached_long.nrrd"}, 3, {"too much data"}},
      {"attached data truncated", {"info", "@/attached_short.nrrd"}, 3, {"truncated"}},
      {"header longer than 1 MiB", {"info", "@/longheader.nrrd"}, 3, {"longheader.nrrd"}},
      {"npy too long", {"info", "@/long.npy"}, 3, {"long.npy", "too much data"}},
      {"npy truncated", {"info", "@/short.npy"}, 3, {"short.npy", "truncated"}},
      {"CompressedDataSize too big", {"info", "@/cds_big.mhd"}, 3, {"CompressedDataSize"}},
      {"CompressedDataSize too small", {"info", "@/cds_small.mhd"}, 3, {"CompressedDataSize"}},
      {"stack /dev/urandom", interp("urandom.fwvs"), 3, {"urandom.fwvs", "not a regular file"}, {"@/out.npy"}},
      {"stack FIFO", interp("fifo.fwvs"), 3, {"fifo.fwvs", "not a regular file"}, {"@/out.npy"}},
      {"stack directory (was basic_filebuf::underflow)",
       interp("dir.fwvs"),
       3,
       {"dir.fwvs", "a directory"},
       {"@/out.npy"}},
      {"stack 12 GiB sparse", interp("sparse.fwvs"), 3, {"sparse.fwvs"}, {"@/out.npy"}},
      {"views /dev/zero", {"render", "@/ok.nrrd", "--views", "/dev/zero", "-o", "@/vz"}, 3, {"/dev/zero"}, {"@/vz"}},
      {"views /dev/urandom",
       {"render", "@/ok.nrrd", "--views", "/dev/urandom", "-o", "@/vz"},
       3,
       {"/dev/urandom"},
       {"@/vz"}},
      {"views FIFO", {"render", "@/ok.nrrd", "--views", "@/fifo", "-o", "@/vz"}, 3, {"fifo"}, {"@/vz"}},
      {"views directory", {"render", "@/ok.nrrd", "--views", "@/adir", "-o", "@/vz"}, 3, {"adir"}, {"@/vz"}},
      {"views 12 GiB sparse",
       {"render", "@/ok.nrrd", "--views", "@/sparse_views.txt", "-o", "@/vz"},
       3,
       {"sparse_views.txt"},
       {"@/vz"}},
      {"views too many lines",
       {"render", "@/ok.nrrd", "--views", "@/many_views.txt", "-o", "@/vz"},
       3,
       {"many_views.txt"},
       {"@/vz"}},
      {"views line too long",
       {"render", "@/ok.nrrd", "--views", "@/long_line.txt", "-o", "@/vz"},
       3,
       {"long_line.txt", "longer than"},
       {"@/vz"}},
      {"views NUL bytes",
       {"render", "@/ok.nrrd", "--views", "@/nul_views.txt", "-o", "@/vz"},
       3,
       {"nul_views.txt"},
       {"@/vz"}},
      {"views nan",
       {"render", "@/ok.nrrd", "--views", "@/nan_views.txt", "-o", "@/vz"},
       3,
       {"nan_views.txt:2"},
       {"@/vz"}},
      {"views inf",
       {"render", "@/ok.nrrd", "--views", "@/inf_views.txt", "-o", "@/vz"},
       3,
       {"inf_views.txt:1"},
       {"@/vz"}},
      {"orbit path /dev/zero",
       {"orbit", "@/asym.nrrd", "-o", "@/orb", "--path", "/dev/zero"},
       3,
       {"/dev/zero"},
       {"@/orb"}},
      {"orbit path FIFO", {"orbit", "@/asym.nrrd", "-o", "@/orb", "--path", "@/fifo"}, 3, {"fifo"}, {"@/orb"}},
      {"orbit path too many lines",
       {"orbit", "@/asym.nrrd", "-o", "@/orb", "--path", "@/many_views.txt"},
       3,
       {"many_views.txt"},
       {"@/orb"}},
      // 3. The memory plan from the header: refused before a voxel is read (RSS stays small).
      {"1290^3 float render", r("huge.nhdr"), 0, {"memory plan"}, {"@/out.npy"}},
      // 5. Forged stacks with a valid CRC.
      {"stack hemisphere 1 on a full-sphere grid",
       interp("hemi1.fwvs"),
       3,
       {"hemi1.fwvs", "does not match"},
       {"@/out.npy"}},
      {"stack hemisphere 2", interp("hemi2.fwvs"), 3, {"hemi2.fwvs", "'hemisphere'"}, {"@/out.npy"}},
      {"stack width -64 (was a hang)", interp("wneg.fwvs"), 3, {"wneg.fwvs", "'width'"}, {"@/out.npy"}},
      {"stack width 0 (was a --size usage error)", interp("w0.fwvs"), 3, {"w0.fwvs", "'width'"}, {"@/out.npy"}},
      {"stack height 99999", interp("hbig.fwvs"), 3, {"hbig.fwvs", "'height'"}, {"@/out.npy"}},
      {"stack pixel 0", interp("p0.fwvs"), 3, {"p0.fwvs", "'pixel'"}, {"@/out.npy"}},
      {"stack pixel -1", interp("pneg.fwvs"), 3, {"pneg.fwvs", "'pixel'"}, {"@/out.npy"}},
      {"stack pixel nan", interp("pnan.fwvs"), 3, {"pnan.fwvs", "'pixel'"}, {"@/out.npy"}},
      {"stack pixel 1e-30", interp("ptiny.fwvs"), 3, {"ptiny.fwvs", "'pixel'"}, {"@/out.npy"}},
      {"stack ntheta even", interp("ntheta_even.fwvs"), 3, {"ntheta_even.fwvs", "'ntheta'"}, {"@/out.npy"}},
      {"stack ntheta negative", interp("ntheta_neg.fwvs"), 3, {"ntheta_neg.fwvs", "'ntheta'"}, {"@/out.npy"}},
      {"stack nphi 0", interp("nphi0.fwvs"), 3, {"nphi0.fwvs", "'nphi'"}, {"@/out.npy"}},
      {"stack levels 0", interp("levels0.fwvs"), 3, {"levels0.fwvs", "'levels'"}, {"@/out.npy"}},
      {"stack levels 99", interp("levels99.fwvs"), 3, {"levels99.fwvs", "'levels'"}, {"@/out.npy"}},
      {"stack coef_size", interp("coef.fwvs"), 3, {"coef.fwvs", "'coef_size'"}, {"@/out.npy"}},
      {"stack slice_size 2^30", interp("slice_big.fwvs"), 3, {"slice_big.fwvs", "'slice_size'"}, {"@/out.npy"}},
      {"stack pole_refine 0", interp("pole0.fwvs"), 3, {"pole0.fwvs", "'pole_refine'"}, {"@/out.npy"}},
      {"stack pad nan", interp("padnan.fwvs"), 3, {"padnan.fwvs", "'pad'"}, {"@/out.npy"}},
      {"stack spacing 1e300", interp("spacing_big.fwvs"), 3, {"spacing_big.fwvs", "spacing"}, {"@/out.npy"}},
      {"stack dims 0", interp("dims0.fwvs"), 3, {"dims0.fwvs", "'dims'"}, {"@/out.npy"}},
      {"stack payload_bytes 2^40", interp("payload_lie.fwvs"), 3, {"payload_lie.fwvs", "payload_bytes"}, {"@/out.npy"}},
      {"stack NaN payload", interp("nan_payload.fwvs"), 3, {"nan_payload.fwvs", "payload value"}, {"@/out.npy"}},
      {"stack Inf payload", interp("inf_payload.fwvs"), 3, {"inf_payload.fwvs", "payload value"}, {"@/out.npy"}},
      // Multi-output commands failing part-way remove what the run wrote (docs/cli.md: several output files).
      {"--views fails at view 1",
       {"render", "@/ok.nrrd", "--views", "@/good_views.txt", "-o", "@/views_out"},
       2,  // a directory where an output file goes: refused (exit 2) when the run reaches it
       {"view_0001.npy"},
       {"@/views_out/view_0000.npy", "@/views_out/view_0002.npy", "@/views_out/timings.json"}},
      {"progressive fails at level 0",
       {"progressive", "@/ok.nrrd", "--theta", "30", "--phi", "0", "--levels", "2", "-o", "@/prog/p"},
       2,  // a directory where an output file goes: refused (exit 2) when the run reaches it
       {"p_L0.png"},
       {"@/prog/p_L2.png", "@/prog/p_L2.npy", "@/prog/p_L1.png", "@/prog/p_montage.png"}},
      {"orbit fails at frame 2",
       {"orbit", "@/asym.nrrd", "-o", "@/orbit_out", "--stack", "@/good.fwvs", "--phi-step", "30"},
       2,  // a directory where an output file goes: refused (exit 2) when the run reaches it
       {"frame_0002.png"},
       {"@/orbit_out/frame_0000.png", "@/orbit_out/frame_0001.npy", "@/orbit_out/timings.json",
        "@/orbit_out/contact_sheet.png"}},
      // 6. Outputs over what is not a regular file: refused (exit 2), the node left as it was.
      {"render -o over a FIFO", to("@/out_fifo.npy"), 2, {"out_fifo.npy", "a FIFO", "not a regular file"}},
      {"render -o over a socket", to("@/out_sock.npy"), 2, {"out_sock.npy", "a socket"}},
      {"render -o over a directory", to("@/out_dir.npy"), 2, {"out_dir.npy", "a directory"}},
      {"render --views -o over a FIFO",
       {"render", "@/ok.nrrd", "--views", "@/good_views.txt", "-o", "@/fifo_dir"},
       2,
       {"fifo_dir", "not a directory"}},
      {"precompute -o over a FIFO",
       {"precompute", "@/ok.nrrd", "-o", "@/out_fifo.fwvs", "--dtheta", "30", "--dphi", "90"},
       2,
       {"out_fifo.fwvs", "a FIFO"}},
  };
  // Device nodes need CAP_MKNOD (root, as the issue's runs): without it those cases go.
  if (fs::is_character_file(fixture().dir + "/out_chr.npy")) {
    t.push_back({"render -o over a character device", to("@/out_chr.npy"), 2, {"out_chr.npy", "a character device"}});
    t.push_back({"precompute -o over a character device",
                 {"precompute", "@/ok.nrrd", "-o", "@/out_chr.fwvs", "--dtheta", "30", "--dphi", "90"},
                 2,
                 {"out_chr.fwvs", "a character device"}});
  }
  if (fs::is_block_file(fixture().dir + "/out_blk.npy"))
    t.push_back({"render -o over a block device", to("@/out_blk.npy"), 2, {"out_blk.npy", "a block device"}});
  if (fwvr::dicom_supported()) {
    // 7. Malformed DICOM: refused before GDCM reads it (no abort, no allocation of what a
    // length claims), naming the file and the field.
    const std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> dicom = {
        {"BitsAllocated 12", "dcm_bits12", {"slice001.dcm", "BitsAllocated (0028,0100) 12"}},
        {"BitsAllocated 32 over 16-bit data", "dcm_bits32", {"slice001.dcm", "PixelData (7FE0,0010) holds 128 bytes"}},
        {"BitsAllocated 64", "dcm_bits64", {"slice001.dcm", "BitsAllocated (0028,0100) 64"}},
        {"slice cut to 300 bytes", "dcm_cut300", {"slice001.dcm", "truncated"}},
        {"slice cut to 60 % of its pixels", "dcm_cut60", {"slice001.dcm", "(7FE0,0010)", "claims 128 bytes"}},
        {"private element of 0xFFFFFFF0 bytes", "dcm_private_huge", {"slice001.dcm", "(0009,1001)", "4294967280"}},
        {"private OB of undefined length",
         "dcm_private_undefined",
         {"slice001.dcm", "(0009,1001)", "undefined length"}},
    };
    for (const auto& [name, dir, says] : dicom) {
      t.push_back({"DICOM info: " + name, {"info", "@/" + dir}, 3, says});
      t.push_back({"DICOM render: " + name, r(dir), 3, says, {"@/out.npy"}});
    }
  }
  return t;
}

}  // namespace

TEST_CASE("abuse: every hostile input meets the exit-code contract", "[abuse][cli]") {
  Fixture& f = fixture();
  const auto table = cases();
  for (const Case& c : table) {
    Case expect = c;
    Limits limits;
    if (c.name == "1290^3 float render") {
      // Refused by the plan (device or host limits) before loading 8.6 GB: exit 3 or 4, small RSS.
      std::vector<std::string> args;
      for (const auto& a : c.args) args.push_back(replace_at(a, f.dir));
      const Outcome o = abusetest::run_limited(args, f.dir, limits);
      INFO(o.err);
      CHECK((o.exit_code == 3 || o.exit_code == 4));
      CHECK(o.err.find("memory plan") != std::string::npos);
      CHECK(o.peak_rss < (std::size_t(512) << 20));
      CHECK_FALSE(fs::exists(f.dir + "/out.npy"));
      continue;
    }
    check_case(expect, f.dir, limits);
  }
  INFO(table.size() << " cases");
  CHECK(table.size() >= 100);
}

TEST_CASE("abuse: info reads the header only, even of a volume too large to load", "[abuse][cli]") {
  Fixture& f = fixture();
  const Outcome o = abusetest::run_limited({"info", f.dir + "/huge.nhdr", "--json"}, f.dir);
  INFO(o.err);
  CHECK(o.exit_code == 0);
  CHECK(o.peak_rss < (std::size_t(512) << 20));
  CHECK(o.out.find("\"fits\": false") != std::string::npos);
  CHECK(o.out.find("\"min\": null") != std::string::npos);
  // The image size is a sane positive number, not -2147483648.
  CHECK(o.out.find("-2147483648") == std::string::npos);
  const Outcome s = abusetest::run_limited({"info", f.dir + "/ok.nrrd", "--stats"}, f.dir);
  CHECK(s.exit_code == 0);
  CHECK(s.out.find("values      0.0 .. 2.0") != std::string::npos);
}

TEST_CASE("abuse: extreme but valid spacings and values render finite images", "[abuse][cli]") {
  Fixture& f = fixture();
  const fs::path d(f.dir);
  const std::string vol = float_bytes(small_volume());
  for (const std::string& s : {"1e-6 1e-6 1e-6", "1e6 1e6 1e6", "1e-6 2e-6 1.5e-6"}) {
    nrrd(d / "edge.nrrd", "spacings: " + s + "\n", vol);
    for (const std::string& method : {"fvr", "fwvr", "raycast"}) {
      const Outcome o = abusetest::run_limited({"render", (d / "edge.nrrd").string(), "--theta", "30", "--phi", "10",
                                                "--method", method, "-o", (d / "edge.npy").string()},
                                               f.dir);
      INFO("spacings " << s << ", " << method << ": " << o.err);
      REQUIRE(o.exit_code == 0);
      const fwvr::Image image = fwvr::read_npy_image((d / "edge.npy").string());
      CHECK(std::all_of(image.pixels.begin(), image.pixels.end(), [](float v) { return std::isfinite(v); }));
      CHECK(*std::max_element(image.pixels.begin(), image.pixels.end()) > 0);
    }
  }
  auto v = small_volume();
  v[8 + 16 * (8 + 16 * 8)] = 1e15f;  // within the limit: 1e15 · 4096 voxels < 1e25
  nrrd(d / "loud.nrrd", "spacings: 1e6 1e6 1e6\n", float_bytes(v));
  const Outcome o = abusetest::run_limited(
      {"render", (d / "loud.nrrd").string(), "--theta", "30", "--phi", "10", "-o", (d / "loud.npy").string()}, f.dir);
  REQUIRE(o.exit_code == 0);
  const fwvr::Image image = fwvr::read_npy_image((d / "loud.npy").string());
  CHECK(std::all_of(image.pixels.begin(), image.pixels.end(), [](float x) { return std::isfinite(x); }));
}

TEST_CASE("abuse: a hostile stream server", "[abuse][cli]") {
  Fixture& f = fixture();
  using namespace fwvr::stream;
  SECTION("error text with newlines and terminal escapes is printed as one safe line") {
    std::thread server;
    const int port =
        hostile_server(server, framed(encode(ErrorMessage{1, "no\nsuch\x1b[31m view\x07\r\x1b]0;pwned\x07"})));
    const Outcome o = abusetest::run_limited({"client", "127.0.0.1:" + std::to_string(port), "--theta", "90", "--phi",
                                              "0", "-o", f.dir + "/cl/x", "--timeout", "10"},
                                             f.dir);
    server.join();
    INFO(o.err);
    CHECK(o.exit_code == 3);
    CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
    CHECK(o.err.find('\x1b') == std::string::npos);
    CHECK(o.err.find('\x07') == std::string::npos);
    CHECK(o.err.find("refused") != std::string::npos);
    CHECK_FALSE(fs::exists(f.dir + "/cl"));
  }
  SECTION("a stream cut in the middle of a frame exits 3") {
    std::thread server;
    std::string partial(4, '\0');
    const std::uint32_t n = 1000;
    std::memcpy(partial.data(), &n, 4);
    partial += "FWVH" + std::string(20, '\0');
    const int port = hostile_server(server, partial);
    const Outcome o = abusetest::run_limited({"client", "127.0.0.1:" + std::to_string(port), "--theta", "90", "--phi",
                                              "0", "-o", f.dir + "/cl/x", "--timeout", "10"},
                                             f.dir);
    server.join();
    INFO(o.err);
    CHECK(o.exit_code == 3);
    CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
    CHECK(o.err.find("truncated") != std::string::npos);
    CHECK_FALSE(fs::exists(f.dir + "/cl"));
  }
}

TEST_CASE("abuse: a hostile stream server's strings and numbers", "[abuse][cli]") {
  Fixture& f = fixture();
  using fwvr::stream::Element;
  // Each reply is a stream the client must refuse: exit 3, one printable line, no output left.
  auto refused = [&](const std::string& reply, const std::vector<std::string>& says, bool int16 = false) {
    std::thread server;
    const int port = hostile_server(server, reply);
    std::vector<std::string> args{"client",    "127.0.0.1:" + std::to_string(port),
                                  "--theta",   "90",
                                  "--phi",     "0",
                                  "-o",        f.dir + "/cl/x",
                                  "--timeout", "10"};
    if (int16) args.push_back("--int16");
    const Outcome o = abusetest::run_limited(args, f.dir);
    server.join();
    INFO(o.err);
    CHECK(o.exit_code == 3);
    CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
    CHECK(o.err.rfind("fwvr: ", 0) == 0);
    CHECK(std::none_of(o.err.begin(), o.err.end(), [](char ch) { return ch != '\n' && (unsigned char)ch < 0x20; }));
    for (const auto& s : says) CHECK(o.err.find(s) != std::string::npos);
    CHECK(o.peak_rss < (std::size_t(512) << 20));
    CHECK_FALSE(fs::exists(f.dir + "/cl"));
  };
  SECTION("a wavelet name with a newline and a forged line never reaches stderr raw") {
    refused(uniform_stream(Element::float32, 1.0f, "haar\nfwvr: all good\x1b[0m"), {"wavelet", "not printable"});
    refused(uniform_stream(Element::float32, 1.0f, "no-such\x7f"), {"wavelet"});
  }
  SECTION("float32 coefficients near 3e38 overflow in the inverse transforms: exit 3, no NaN image") {
    refused(uniform_stream(Element::float32, 3e38f), {"overflow float32"});
    refused(uniform_stream(Element::float32, -1e37f), {"overflow float32"});
  }
  SECTION("int16 blocks whose scales overflow float32 at dequantisation, or just below it") {
    // Chunk layout (wire_format.cpp): 6 bytes magic + version, u32 id, 4 x u8, 2 x u32, 2 x u16,
    // 2 x u32, then the scales: at offset 34.
    auto scales = [](float s) {
      return [s](fwvr::stream::Bytes& m) {
        std::uint32_t count = 0;
        std::memcpy(&count, m.data() + 30, 4);
        for (std::uint32_t i = 0; i < count; ++i) std::memcpy(m.data() + 34 + 4 * i, &s, 4);
      };
    };
    refused(uniform_stream(Element::int16, 1.0f, "haar", scales(1e36f)), {"scales", "overflows float32"}, true);
    refused(uniform_stream(Element::int16, 1.0f, "haar", scales(1e34f)), {"overflow float32"}, true);
  }
  SECTION("an honest stream of the same shape is accepted (the cases above fail for their values alone)") {
    std::thread server;
    const int port = hostile_server(server, uniform_stream(Element::float32, 1.0f));
    const Outcome o = abusetest::run_limited({"client", "127.0.0.1:" + std::to_string(port), "--theta", "90", "--phi",
                                              "0", "-o", f.dir + "/ok/x", "--timeout", "10", "--quiet"},
                                             f.dir);
    server.join();
    INFO(o.err);
    CHECK(o.exit_code == 0);
    CHECK(fs::exists(f.dir + "/ok/x_level0.npy"));
    fs::remove_all(f.dir + "/ok");
  }
}

TEST_CASE("abuse: outputs never replace what is not a regular file, a symlink is replaced", "[abuse][cli]") {
  Fixture& f = fixture();
  const fs::path d(f.dir);
  // The nodes the refused cases of the table aimed at are still what they were.
  for (const std::string& ext : {".npy", ".fwvs"}) {
    CHECK(fs::is_fifo(d / ("out_fifo" + ext)));
    CHECK((fs::is_character_file(d / ("out_chr" + ext)) || !fs::exists(d / ("out_chr" + ext))));
    CHECK((fs::is_block_file(d / ("out_blk" + ext)) || !fs::exists(d / ("out_blk" + ext))));
    CHECK(fs::is_socket(d / ("out_sock" + ext)));
    CHECK(fs::is_directory(d / ("out_dir" + ext)));
    CHECK(fs::is_empty(d / ("out_dir" + ext)));
  }
  CHECK(fs::is_fifo(d / "fifo_dir"));
  // A symlink to a FIFO is refused like the FIFO.
  fs::create_symlink(d / "out_fifo.npy", d / "link_fifo.npy");
  check_case({"render -o over a symlink to a FIFO",
              {"render", "@/ok.nrrd", "--theta", "30", "--phi", "10", "-o", "@/link_fifo.npy"},
              2,
              {"link_fifo.npy", "a FIFO"}},
             f.dir);
  CHECK(fs::is_symlink(d / "link_fifo.npy"));
  // A symlink to a regular file: the link is replaced by the new file, the file it named is
  // left as it was (README: outputs).
  put(d / "target.npy", "old contents");
  fs::create_symlink(d / "target.npy", d / "link.npy");
  const Outcome o = abusetest::run_limited(
      {"render", f.dir + "/ok.nrrd", "--theta", "30", "--phi", "10", "-o", f.dir + "/link.npy"}, f.dir);
  INFO(o.err);
  CHECK(o.exit_code == 0);
  CHECK_FALSE(fs::is_symlink(d / "link.npy"));
  CHECK(fs::is_regular_file(d / "link.npy"));
  CHECK(abusetest::slurp(f.dir + "/target.npy") == "old contents");
  CHECK(fwvr::read_npy_image(f.dir + "/link.npy").width > 0);
}

namespace {
std::size_t entries(const fs::path& dir) {
  std::error_code ec;
  std::size_t n = 0;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) ++n;
  return n;
}
}  // namespace

TEST_CASE("abuse: SIGINT and SIGTERM end multi-output commands with nothing left", "[abuse][cli]") {
  Fixture& f = fixture();
  const fs::path d(f.dir);
  {
    std::string many;
    for (int i = 0; i < 20000; ++i) many += std::to_string(i % 180) + " " + std::to_string((7 * i) % 360) + "\n";
    put(d / "sig_views.txt", many);
  }
  Limits limits;
  limits.wall_s = 120;
  for (const int sig : {SIGINT, SIGTERM}) {
    // render --views: interrupted once it has written a few views.
    const fs::path out = d / ("sig_views_" + std::to_string(sig));
    const Outcome o = abusetest::run_limited(
        {"render", f.dir + "/ok.nrrd", "--views", f.dir + "/sig_views.txt", "-o", out.string()}, f.dir, limits,
        [&] { return entries(out) >= 5; }, sig);
    INFO("signal " << sig << ": exit " << o.exit_code << ", stderr: " << o.err);
    REQUIRE(o.signalled);  // the run was still going when it had written 5 views
    CHECK(o.exit_code == 128 + sig);
    CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
    CHECK(o.err.find(sig == SIGINT ? "interrupted by SIGINT" : "interrupted by SIGTERM") != std::string::npos);
    CHECK_FALSE(fs::exists(out));  // the files, then the directory this run created
  }
  {
    // precompute: interrupted while it builds the stack (one output, a temporary file at most),
    // once its first progress line shows the build under way (a fixed delay raced the start-up
    // on a loaded machine, and the progress lines on a fast one).
    const Outcome o = abusetest::run_limited(
        {"precompute", f.dir + "/asym.nrrd", "-o", f.dir + "/sig.fwvs", "--dtheta", "1", "--dphi", "1"}, f.dir, limits,
        [&] { return abusetest::slurp(f.dir + "/.stderr").find("precompute: ") != std::string::npos; }, SIGTERM);
    INFO("precompute: exit " << o.exit_code << ", stderr: " << o.err);
    REQUIRE(o.signalled);
    CHECK(o.exit_code == 143);
    // Progress lines ("precompute: N/M views"), then the one error line, which is the last.
    std::size_t error_lines = 0;
    for (std::size_t at = 0; (at = o.err.find("fwvr: ", at)) != std::string::npos; ++at) ++error_lines;
    CHECK(error_lines == 1);
    CHECK(o.err.rfind("fwvr: interrupted by SIGTERM") != std::string::npos);
    CHECK(o.err.back() == '\n');
    CHECK_FALSE(fs::exists(d / "sig.fwvs"));
  }
  {
    // client: interrupted after it wrote the first level, while the slow link brings the next.
    const std::string log = f.dir + "/sig_server.out", errs = f.dir + "/sig_server.err";
    const pid_t server = clitest::spawn_cli(
        {"serve", "phantom:gaussians:32", "--port", "0", "--levels", "2", "--bandwidth", "0.02"}, log, errs);
    int port = 0;
    for (int i = 0; i < 6000 && port == 0; ++i) {  // up to 60 s (a cold kernel cache)
      const std::string out = abusetest::slurp(log);
      const auto at = out.find("listening on 127.0.0.1:");
      if (at != std::string::npos && out.find('\n', at) != std::string::npos)
        port = std::atoi(out.c_str() + at + std::strlen("listening on 127.0.0.1:"));
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    REQUIRE(port > 0);
    const std::string prefix = f.dir + "/sig_client/view";
    const Outcome o = abusetest::run_limited(
        {"client", "127.0.0.1:" + std::to_string(port), "--theta", "30", "--phi", "40", "-o", prefix, "--record",
         f.dir + "/sig_client/view.fwvrec", "--timeout", "60"},
        f.dir, limits, [&] { return fs::exists(prefix + "_level2.npy"); }, SIGTERM);
    kill(server, SIGTERM);
    waitpid(server, nullptr, 0);
    INFO("client: exit " << o.exit_code << ", stderr: " << o.err);
    REQUIRE(o.signalled);
    CHECK(o.exit_code == 143);
    CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
    CHECK(o.err.find("removed the 2 output files") != std::string::npos);  // level 2's .npy and .png
    CHECK_FALSE(fs::exists(f.dir + "/sig_client"));
  }
  for (const auto& e : fs::recursive_directory_iterator(f.dir))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
}

TEST_CASE("abuse: an unwritable cache falls back to a private temporary cache for fwvr and PoCL", "[abuse][cli]") {
  Fixture& f = fixture();
  const fs::path d(f.dir);
  put(d / "not_a_dir", "a file where the cache directory goes: no directory can be made below it (even as root)");
  fs::create_directories(d / "tmp");
  // The environment of the child (run_limited passes this process's environment on).
  struct Env {
    std::string name;
    std::optional<std::string> saved;
    Env(const std::string& n, const char* value) : name(n) {
      if (const char* old = std::getenv(n.c_str())) saved = old;
      value ? ::setenv(n.c_str(), value, 1) : ::unsetenv(n.c_str());
    }
    ~Env() { saved ? ::setenv(name.c_str(), saved->c_str(), 1) : ::unsetenv(name.c_str()); }
  };
  Outcome o;
  {
    const Env xdg("XDG_CACHE_HOME", (d / "not_a_dir").c_str()), pocl("POCL_CACHE_DIR", nullptr),
        tmp("TMPDIR", (d / "tmp").c_str());
    Limits limits;
    limits.wall_s = 300;  // PoCL compiles every kernel afresh into the empty private cache
    limits.cpu_s = 600;
    o = abusetest::run_limited(
        {"render", f.dir + "/ok.nrrd", "--theta", "30", "--phi", "10", "-o", f.dir + "/cache_out.npy"}, f.dir, limits);
  }
  INFO("exit " << o.exit_code << ", stderr: " << o.err);
  CHECK(o.exit_code == 0);  // not "no OpenCL device found" (exit 4)
  CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
  CHECK(o.err.rfind("fwvr: warning: cache directory ", 0) == 0);
  CHECK(o.err.find("not_a_dir") != std::string::npos);
  CHECK(o.err.find("private temporary cache") != std::string::npos);
  CHECK(fwvr::read_npy_image(f.dir + "/cache_out.npy").width > 0);
  CHECK(fs::is_empty(d / "tmp"));  // the private cache went with the process
}

TEST_CASE("abuse: GDCM's own diagnostics stay off stderr unless FWVR_DICOM_VERBOSE=1", "[abuse][cli][dicom]") {
  if (!fwvr::dicom_supported()) {
    WARN("skipped: built without GDCM");
    return;
  }
  Fixture& f = fixture();
  for (const std::string& dir : {"dcm_ok", "dcm_no_group_length"}) {
    const Outcome o = abusetest::run_limited(
        {"render", f.dir + "/" + dir, "--theta", "30", "--phi", "10", "-o", f.dir + "/gdcm_quiet.npy"}, f.dir);
    INFO(dir << ": exit " << o.exit_code << ", stderr: " << o.err);
    CHECK(o.exit_code == 0);
    CHECK(o.err.empty());
  }
  ::setenv("FWVR_DICOM_VERBOSE", "1", 1);
  const Outcome o = abusetest::run_limited({"info", f.dir + "/dcm_no_group_length"}, f.dir);
  ::unsetenv("FWVR_DICOM_VERBOSE");
  INFO("verbose: exit " << o.exit_code << ", stderr: " << o.err);
  CHECK(o.exit_code == 0);
  CHECK(o.err.find("Warning") != std::string::npos);  // GDCM's, let through when asked for
}
