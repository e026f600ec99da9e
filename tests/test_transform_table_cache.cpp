// The accuracy model's kernel-transform tables kept across processes (accuracy_model.hpp):
// a table read back from its cache file is the built table bit for bit (so plans do not
// depend on whether the cache was warm), and a damaged, truncated or foreign file is refused,
// which makes the planner build the table again.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "base/cache_file.hpp"
#include "pipeline/accuracy_model.hpp"
#include "test_io_helpers.hpp"

using namespace fwvr;
using namespace fwvr::detail;
using fwvr::base::cache_dir;
using fwvr::base::read_cache_file;
using fwvr::base::write_cache_file;

namespace {
bool same_table(const TransformTable& a, const TransformTable& b) {
  for (int i = 0; i <= 9 * 512; ++i) {  // every table point and every half-way point
    const double xi = i / 512.0;
    if (a(xi) != b(xi) || a(-xi) != b(-xi)) return false;
  }
  return true;
}
}  // namespace

TEST_CASE("a kernel-transform table survives its cache file bit for bit, damaged files are refused",
          "[tolerance][cache]") {
  const KernelFunction kernel = make_kernel_function(SpectrumKernel::es6, 1.25, 0);
  const TransformTable built(kernel);
  const std::string bytes = built.serialise();
  const auto back = TransformTable::deserialise(bytes, kernel);
  REQUIRE(back);
  CHECK(same_table(*back, built));
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;  // a value's bit: the CRC no longer matches
  CHECK_FALSE(TransformTable::deserialise(flipped, kernel));
  CHECK_FALSE(TransformTable::deserialise(bytes.substr(0, bytes.size() - 1), kernel));
  CHECK_FALSE(TransformTable::deserialise("", kernel));
  std::string foreign = bytes;
  foreign[6] = '9';  // another layout's magic
  CHECK_FALSE(TransformTable::deserialise(foreign, kernel));
  // An intact table (valid magic and CRC) of another kernel, width or β is not this one's.
  for (const KernelFunction& other :
       {make_kernel_function(SpectrumKernel::es4, 1.25, 0), make_kernel_function(SpectrumKernel::es6, 1.25, 12.0),
        make_kernel_function(SpectrumKernel::keys, 1.25, 0)}) {
    INFO(spectrum_kernel_name(other.kernel) << " beta " << other.beta);
    const std::string theirs = TransformTable(other).serialise();
    REQUIRE(TransformTable::deserialise(theirs, other));
    CHECK_FALSE(TransformTable::deserialise(theirs, kernel));
  }
}

TEST_CASE("a valid table of another kernel under this kernel's file name is rebuilt, not used", "[tolerance][cache]") {
  iotest::TempDir dir;
  const char* old = std::getenv("XDG_CACHE_HOME");
  const std::string saved = old ? old : "";
  ::setenv("XDG_CACHE_HOME", dir.path().string().c_str(), 1);
  // βs no other test plans, so this process has made neither table yet.
  const KernelFunction kernel = make_kernel_function(SpectrumKernel::es8, 1.5, 11.0625);
  const KernelFunction other = make_kernel_function(SpectrumKernel::es8, 1.5, 5.0625);
  const std::string path = cache_dir() + "/" + transform_table_file(kernel);
  write_cache_file(cache_dir(), path, TransformTable(other).serialise());  // swapped in, magic and CRC valid
  const TransformTable& table = transform_table(kernel);
  if (old)
    ::setenv("XDG_CACHE_HOME", saved.c_str(), 1);
  else
    ::unsetenv("XDG_CACHE_HOME");
  CHECK(same_table(table, TransformTable(kernel)));
  CHECK_FALSE(same_table(table, TransformTable(other)));
  // ... and the file now holds this kernel's table.
  const auto rewritten = TransformTable::deserialise(read_cache_file(path, 1 << 20), kernel);
  REQUIRE(rewritten);
  CHECK(same_table(*rewritten, table));
}

TEST_CASE("transform_table writes its cache file and the file holds the same table", "[tolerance][cache]") {
  iotest::TempDir dir;
  const char* old = std::getenv("XDG_CACHE_HOME");
  const std::string saved = old ? old : "";
  ::setenv("XDG_CACHE_HOME", dir.path().string().c_str(), 1);
  // A β no other test plans, so this process has not made its table yet.
  const KernelFunction kernel = make_kernel_function(SpectrumKernel::es4, 1.5, 7.3125);
  const TransformTable& table = transform_table(kernel);
  const std::string path = cache_dir() + "/" + transform_table_file(kernel);
  if (old)
    ::setenv("XDG_CACHE_HOME", saved.c_str(), 1);
  else
    ::unsetenv("XDG_CACHE_HOME");
  REQUIRE(std::filesystem::exists(path));
  const auto cached = TransformTable::deserialise(read_cache_file(path, 1 << 20), kernel);
  REQUIRE(cached);
  CHECK(same_table(*cached, table));
  CHECK(same_table(*cached, TransformTable(kernel)));
}
