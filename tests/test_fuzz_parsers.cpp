// Mutation fuzzing of the header parsers and the full readers: every call must either
// return or throw fwvr::Error (never another exception type, never crash). Fixed seeds.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "nifti_bytes.hpp"
#include "test_io_helpers.hpp"

namespace {

const char* const kNumbers[] = {"99999999999999999999999",
                                "-1",
                                "-0",
                                "nan",
                                "NaN",
                                "inf",
                                "-inf",
                                "1e308",
                                "1e-400",
                                "0",
                                "18446744073709551615",
                                "18446744073709551616",
                                "4294967296",
                                "2147483648",
                                "2147483647",
                                "65536",
                                "-9223372036854775808",
                                "0x10",
                                "1.5",
                                "",
                                " ",
                                "3 3",
                                "1e999999"};
const char kSpecial[] = {'\0', '\n', '\r', ':', '=', '(', ')', ',', '\'', '"', '%', ' ', '#', '{', '}', '\x93', '\xff'};

std::string mutate_once(std::string s, std::mt19937& rng) {
  auto pick = [&](std::size_t n) {
    return n == 0 ? std::size_t(0) : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
  };
  switch (pick(9)) {
    case 0:  // bit flip
      if (!s.empty()) s[pick(s.size())] ^= static_cast<char>(1u << pick(8));
      break;
    case 1: {  // insertion of random bytes
      const std::size_t at = pick(s.size() + 1);
      std::string ins;
      for (std::size_t k = 0, n = 1 + pick(8); k < n; ++k) ins += static_cast<char>(pick(256));
      s.insert(at, ins);
      break;
    }
    case 2:  // deletion of a range
      if (!s.empty()) {
        const std::size_t at = pick(s.size());
        s.erase(at, 1 + pick(std::min<std::size_t>(16, s.size() - at)));
      }
      break;
    case 3:  // truncation
      s.resize(pick(s.size() + 1));
      break;
    case 4: {  // a number replaced by something huge/negative/NaN
      std::vector<std::size_t> starts;
      for (std::size_t i = 0; i < s.size(); ++i)
        if (s[i] >= '0' && s[i] <= '9' && (i == 0 || s[i - 1] < '0' || s[i - 1] > '9')) starts.push_back(i);
      if (!starts.empty()) {
        const std::size_t at = starts[pick(starts.size())];
        std::size_t end = at;
        while (end < s.size() && ((s[end] >= '0' && s[end] <= '9') || s[end] == '.')) ++end;
        s.replace(at, end - at, kNumbers[pick(std::size(kNumbers))]);
      }
      break;
    }
    case 5: {  // a line duplicated
      std::vector<std::size_t> lines{0};
      for (std::size_t i = 0; i < s.size(); ++i)
        if (s[i] == '\n') lines.push_back(i + 1);
      const std::size_t at = lines[pick(lines.size())];
      const std::size_t nl = s.find('\n', at);
      const std::string line = s.substr(at, nl == std::string::npos ? std::string::npos : nl - at + 1);
      s.insert(lines[pick(lines.size())], line);
      break;
    }
    case 6:  // a special character
      if (!s.empty()) s[pick(s.size())] = kSpecial[pick(sizeof kSpecial)];
      break;
    case 7: {  // a line deleted
      std::vector<std::size_t> lines{0};
      for (std::size_t i = 0; i < s.size(); ++i)
        if (s[i] == '\n') lines.push_back(i + 1);
      const std::size_t at = lines[pick(lines.size())];
      const std::size_t nl = s.find('\n', at);
      s.erase(at, nl == std::string::npos ? std::string::npos : nl - at + 1);
      break;
    }
    default: {  // a chunk of the text repeated
      if (!s.empty()) {
        const std::size_t at = pick(s.size());
        s.insert(pick(s.size() + 1), s.substr(at, 1 + pick(32)));
      }
      break;
    }
  }
  return s;
}

std::string mutate(const std::string& s, std::mt19937& rng) {
  std::string out = s;
  const int n = std::uniform_int_distribution<int>(1, 4)(rng);
  for (int k = 0; k < n; ++k) out = mutate_once(std::move(out), rng);
  return out;
}

std::string printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(c));
      out += buf;
    }
  }
  return out;
}

// FWVR_FUZZ_SCALE=N in the environment runs N times as many mutations (for long local runs).
int fuzz_scale() {
  const char* env = std::getenv("FWVR_FUZZ_SCALE");
  const int n = env ? std::atoi(env) : 1;
  return n >= 1 ? n : 1;
}

struct Tally {
  std::size_t ok = 0, error = 0, bad = 0;
  std::string first_bad;
};

// Runs `call` and tallies the outcome; anything but fwvr::Error is a failure.
void run_one(Tally& t, const std::string& input, const std::function<void()>& call) {
  try {
    call();
    ++t.ok;
  } catch (const fwvr::Error&) {
    ++t.error;
  } catch (const std::exception& e) {
    if (t.bad++ == 0) t.first_bad = std::string(e.what()) + " on input: " + printable(input);
  } catch (...) {
    if (t.bad++ == 0) t.first_bad = "unknown exception on input: " + printable(input);
  }
}

bool sane(const fwvr::HeaderInfo& h) {
  const double n = static_cast<double>(h.dims[0]) * static_cast<double>(h.dims[1]) * static_cast<double>(h.dims[2]);
  return n >= 1 && n <= static_cast<double>(fwvr::kMaxVoxels) && !h.type.empty();
}

void fuzz_parser(const std::vector<std::string>& seeds,
                 const std::function<fwvr::HeaderInfo(const std::string&)>& parse, unsigned seed) {
  for (const auto& s : seeds) REQUIRE_NOTHROW(parse(s));  // the seeds themselves are valid
  std::mt19937 rng(seed);
  Tally t;
  std::size_t insane = 0;
  const int kIterations = 12000 * fuzz_scale();
  for (int i = 0; i < kIterations; ++i) {
    const std::string input = mutate(seeds[static_cast<std::size_t>(i) % seeds.size()], rng);
    run_one(t, input, [&] {
      if (!sane(parse(input))) ++insane;
    });
  }
  INFO(t.first_bad);
  CHECK(t.bad == 0);
  CHECK(insane == 0);
  CHECK(t.ok + t.error + t.bad == static_cast<std::size_t>(kIterations));
  CHECK(t.error > 0);  // the mutations do reach the error paths
  CHECK(t.ok > 0);     // ... and many inputs stay valid
}

std::string npy_seed(const std::string& descr, const std::string& shape, int version) {
  return iotest::npy(descr, shape, "", version);
}

}  // namespace

TEST_CASE("fuzz parse_nrrd_header", "[fuzz]") {
  const std::vector<std::string> seeds = {
      "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 256 256 113\nspace dimension: 3\n"
      "space directions: (1,0,0) (0,1,0) (0,0,2)\nspace origin: (-127.5,-127.5,-112)\nendian: little\n"
      "encoding: gzip\ndata file: ct.raw.gz\n",
      "NRRD0005\n# comment\ntype: float\ndimension: 3\nsizes: 4 5 6\nspacings: 0.5 1 2\nendian: big\n"
      "encoding: raw\nbyte skip: 0\nline skip: 1\nkey:=value\n\n\x01\x02\x03",
      "NRRD0001\ntype: unsigned char\ndimension: 3\nsizes: 1 1 1\nencoding: ascii\n\n7\n",
      "NRRD0004\ntype: signed short int\ndimension: 3\nsizes: 3 2 2\nendian: little\nencoding: gz\n"
      "byteskip: 5\ndatafile: ./data/v.raw.gz\n",
  };
  fuzz_parser(
      seeds, [](const std::string& s) { return fwvr::parse_nrrd_header(s); }, 1234u);
}

TEST_CASE("fuzz parse_metaimage_header", "[fuzz]") {
  const std::vector<std::string> seeds = {
      "ObjectType = Image\nNDims = 3\nDimSize = 256 256 108\nElementSpacing = 0.9570312 0.9570312 1.5\n"
      "BinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\nElementType = MET_SHORT\n"
      "ElementDataFile = head.raw\n",
      "NDims = 3\nDimSize = 3 2 2\nElementSize = 1 1 1\nElementNumberOfChannels = 1\nCompressedData = True\n"
      "CompressedDataSize = 31\nElementByteOrderMSB = True\nHeaderSize = 0\nElementType = MET_FLOAT\n"
      "ElementDataFile = LOCAL\n\x78\x9c\x01\x02",
      "NDims = 3\r\nDimSize = 1 1 1\r\nBinaryData = False\r\nElementType = MET_UCHAR\r\nElementDataFile = LOCAL\r\n5\n",
  };
  fuzz_parser(
      seeds, [](const std::string& s) { return fwvr::parse_metaimage_header(s); }, 5678u);
}

TEST_CASE("fuzz parse_npy_header", "[fuzz]") {
  const std::vector<std::string> seeds = {
      npy_seed("<f4", "(2, 3, 4)", 1),
      npy_seed(">i2", "(113, 256, 256)", 2),
      npy_seed("|u1", "(1, 1, 1)", 1) + std::string(1, '\x05'),
      npy_seed("<f8", "(7, 1, 3)", 3),
  };
  fuzz_parser(
      seeds, [](const std::string& s) { return fwvr::parse_npy_header(s); }, 9012u);
}

TEST_CASE("fuzz the full readers on mutated small files", "[fuzz]") {
  iotest::TempDir dir;
  // Seeds: {file name, contents, optional data file name, data contents}.
  struct Seed {
    std::string name, contents, data_name, data;
  };
  std::vector<Seed> seeds;
  fwvr::Volume vol = iotest::ramp_volume(4, 3, 2);
  fwvr::write_nrrd(dir.file("seed-raw.nrrd"), vol, false);
  fwvr::write_nrrd(dir.file("seed-gz.nrrd"), vol, true);
  const std::string gz_payload = iotest::nrrd_payload(dir.file("seed-gz.nrrd"));
  seeds.push_back({"a.nrrd", iotest::read_bytes(dir.file("seed-raw.nrrd")), "", ""});
  seeds.push_back({"b.nrrd", iotest::read_bytes(dir.file("seed-gz.nrrd")), "", ""});
  seeds.push_back({"c.nhdr",
                   "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nendian: little\nencoding: gzip\n"
                   "data file: c.raw.gz\n",
                   "c.raw.gz", gz_payload});
  const std::vector<std::int16_t> shorts{-3, -2, -1, 0, 1, 2, 3, 4, 5, 6, 7, 8};
  seeds.push_back({"d.nhdr",
                   "NRRD0004\ntype: short\ndimension: 3\nsizes: 3 2 2\nendian: big\nencoding: raw\n"
                   "data file: d.raw\n",
                   "d.raw", iotest::pack(shorts, true)});
  const std::string mha_head =
      "NDims = 3\nDimSize = 4 3 2\nCompressedData = True\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n";
  seeds.push_back({"e.mha", mha_head + iotest::real_zlib_of_floats(dir, vol.voxels), "", ""});
  seeds.push_back({"f.mhd", "NDims = 3\nDimSize = 3 2 2\nElementType = MET_SHORT\nElementDataFile = f.raw\n", "f.raw",
                   iotest::pack(shorts, false)});
  seeds.push_back({"g.npy", npy_seed("<i2", "(2, 2, 3)", 1) + iotest::pack(shorts, false), "", ""});
  seeds.push_back({"h.raw.gz",
                   iotest::gzip_wrap(gz_payload.substr(10, gz_payload.size() - 18), iotest::pack(vol.voxels, false)),
                   "", ""});
  if (fwvr::nifti_supported()) {  // NIfTI-1, plain and gzipped, through the NIfTI library
    const float offset[3] = {1, -2, 3};
    const std::string nii = niftitest::nifti1_int16(3, 2, 2, shorts, 0.5f, 1, 2, 2, -1, offset);
    seeds.push_back({"i.nii", nii, "", ""});
    seeds.push_back({"j.nii.gz", iotest::gzip_wrap(iotest::deflate_stored(nii), nii), "", ""});
  }
  fwvr::RawOptions raw;
  raw.dims = std::array<std::size_t, 3>{4, 3, 2};
  raw.type = "float";
  for (const Seed& s : seeds) {
    iotest::write_bytes(dir.file(s.name), s.contents);
    if (!s.data_name.empty()) iotest::write_bytes(dir.file(s.data_name), s.data);
    INFO(s.name);
    REQUIRE_NOTHROW(fwvr::load_volume_file(dir.file(s.name), s.name == "h.raw.gz" ? raw : fwvr::RawOptions{}));
  }

  std::mt19937 rng(424242u);
  Tally t;
  std::size_t wrong_size = 0, slab_differs = 0;
  const int kIterations = 800 * fuzz_scale();
  for (int i = 0; i < kIterations; ++i) {
    const Seed& s = seeds[static_cast<std::size_t>(i) % seeds.size()];
    const std::string path = dir.file(s.name);
    std::string contents = s.contents, data = s.data;
    if (!s.data_name.empty() && (rng() & 1u))
      data = mutate(data, rng);
    else
      contents = mutate(contents, rng);
    iotest::write_bytes(path, contents);
    if (!s.data_name.empty()) iotest::write_bytes(dir.file(s.data_name), data);
    const fwvr::RawOptions opts = s.name == "h.raw.gz" ? raw : fwvr::RawOptions{};
    run_one(t, contents, [&] {
      const fwvr::Volume v = fwvr::load_volume_file(path, opts);
      if (v.voxels.size() != v.count() || v.count() == 0) ++wrong_size;
      // A file the whole read accepts gives its upper planes to the slab reader, unchanged.
      const std::size_t half = v.dims[2] / 2, plane = v.dims[0] * v.dims[1];
      try {
        const fwvr::Volume upper = fwvr::read_volume_planes(path, opts, half, v.dims[2]);
        if (upper.voxels.size() != (v.dims[2] - half) * plane ||
            !std::equal(upper.voxels.begin(), upper.voxels.end(), v.voxels.begin() + std::ptrdiff_t(half * plane)))
          ++slab_differs;
      } catch (const fwvr::Error&) {
        ++slab_differs;  // refused what the whole read accepted
      }
    });
    // The slab reader alone, on every mutant: a clean error or a volume, never a crash.
    run_one(t, contents, [&] { fwvr::read_volume_planes(path, opts, 0, 1); });
  }
  INFO(t.first_bad);
  CHECK(t.bad == 0);
  CHECK(wrong_size == 0);
  CHECK(slab_differs == 0);
  CHECK(t.error > 0);
}
