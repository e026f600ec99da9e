#include "cl/program_cache.hpp"

#include <cstdint>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <vector>

#include "base/byte_codec.hpp"
#include "base/cache_file.hpp"
#include "base/messages.hpp"
#include "fwvr/error.hpp"

namespace fwvr::detail {

namespace {
constexpr char kMagic[4] = {'F', 'W', 'P', 'B'};
constexpr std::size_t kMaxFileBytes = std::size_t(64) << 20;

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}
}  // namespace

std::string program_cache_key(const DeviceInfo& device, const std::string& options, const std::string& source) {
  std::ostringstream key;
  key << device.platform << '\n'
      << device.name << '\n'
      << device.version << '\n'
      << device.driver << '\n'
      << options << '\n'
      << source;
  return key.str();
}

std::string program_cache_path(const std::string& file, const std::string& key) {
  const std::string dir = base::cache_dir();
  if (dir.empty()) return {};
  std::ostringstream name;
  name << "program-" << file << "-" << std::hex << std::setw(16) << std::setfill('0') << fnv1a(key) << ".bin";
  return dir + "/" + base::cache_file_name(name.str());
}

cl_program load_program_binary(cl_context context, cl_device_id device, const std::string& path, const std::string& key,
                               const std::string& options) {
  if (path.empty()) return nullptr;
  const std::string text = base::read_cache_file(path, kMaxFileBytes);
  if (text.empty()) return nullptr;
  const unsigned char* binary = nullptr;
  std::size_t binary_size = 0;
  try {
    base::ByteReader in(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), path);
    in.expect_start(kMagic);
    in.expect_trailing_crc();
    const auto key_size = in.get<std::uint64_t>("key size");
    if (key_size != key.size()) return nullptr;
    if (key.compare(0, key.size(), reinterpret_cast<const char*>(in.take(key_size, "key")), key_size) != 0)
      return nullptr;  // another program whose key hashed alike
    binary_size = in.get<std::uint64_t>("binary size");
    binary = in.take(binary_size, "binary");
    in.expect_end();
  } catch (const Error&) {
    return nullptr;  // damaged: rebuilt from source and rewritten
  }
  cl_int status = CL_SUCCESS, err = CL_SUCCESS;
  cl_program program = clCreateProgramWithBinary(context, 1, &device, &binary_size, &binary, &status, &err);
  if (err != CL_SUCCESS || status != CL_SUCCESS || !program) {
    if (program) clReleaseProgram(program);
    return nullptr;
  }
  if (clBuildProgram(program, 1, &device, options.c_str(), nullptr, nullptr) != CL_SUCCESS) {
    clReleaseProgram(program);
    return nullptr;
  }
  return program;
}

void store_program_binary(cl_program program, const std::string& path, const std::string& key) {
  if (path.empty()) return;
  std::size_t size = 0;
  if (clGetProgramInfo(program, CL_PROGRAM_BINARY_SIZES, sizeof size, &size, nullptr) != CL_SUCCESS || size == 0 ||
      size > kMaxFileBytes)
    return;
  std::vector<unsigned char> binary(size);
  unsigned char* at = binary.data();
  if (clGetProgramInfo(program, CL_PROGRAM_BINARIES, sizeof at, &at, nullptr) != CL_SUCCESS) return;
  base::ByteWriter out(size + key.size() + 64);
  out.put_raw(kMagic, sizeof kMagic);
  out.put(std::uint16_t{1});
  out.put(std::uint64_t(key.size()));
  out.put_raw(key.data(), key.size());
  out.put(std::uint64_t(size));
  out.put_raw(binary.data(), size);
  out.put_crc();
  const std::vector<std::uint8_t>& bytes = out.bytes();
  base::write_cache_file(std::filesystem::path(path).parent_path().string(), path,
                         std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace fwvr::detail
