#include "io/voxel_convert.hpp"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "base/bounded_read.hpp"
#include "base/messages.hpp"
#include "base/text.hpp"

namespace fwvr::io {

using namespace base;  // the readers' bounded reads, messages and parsers

std::size_t type_size(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
    case VoxelType::Int8:
      return 1;
    case VoxelType::UInt16:
    case VoxelType::Int16:
      return 2;
    case VoxelType::UInt32:
    case VoxelType::Int32:
    case VoxelType::Float:
      return 4;
    case VoxelType::UInt64:
    case VoxelType::Int64:
    case VoxelType::Double:
      return 8;
  }
  return 1;
}

const char* type_name(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return "uint8";
    case VoxelType::Int8:
      return "int8";
    case VoxelType::UInt16:
      return "uint16";
    case VoxelType::Int16:
      return "int16";
    case VoxelType::UInt32:
      return "uint32";
    case VoxelType::Int32:
      return "int32";
    case VoxelType::UInt64:
      return "uint64";
    case VoxelType::Int64:
      return "int64";
    case VoxelType::Float:
      return "float";
    case VoxelType::Double:
      return "double";
  }
  return "?";
}

std::optional<VoxelType> type_from_name(std::string_view canonical) {
  const std::string n = lower(trim(canonical));
  for (VoxelType t : {VoxelType::UInt8, VoxelType::Int8, VoxelType::UInt16, VoxelType::Int16, VoxelType::UInt32,
                      VoxelType::Int32, VoxelType::UInt64, VoxelType::Int64, VoxelType::Float, VoxelType::Double})
    if (n == type_name(t)) return t;
  if (n == "float32") return VoxelType::Float;
  if (n == "float64") return VoxelType::Double;
  return std::nullopt;
}

std::optional<VoxelType> nrrd_type(std::string_view name) {
  // Normalise: lower case, single spaces.
  std::string n;
  for (std::string_view w : split_ws(name)) {
    if (!n.empty()) n += ' ';
    n += lower(w);
  }
  struct Entry {
    const char* name;
    VoxelType type;
  };
  static const Entry table[] = {
      {"signed char", VoxelType::Int8},
      {"int8", VoxelType::Int8},
      {"int8_t", VoxelType::Int8},
      {"uchar", VoxelType::UInt8},
      {"unsigned char", VoxelType::UInt8},
      {"uint8", VoxelType::UInt8},
      {"uint8_t", VoxelType::UInt8},
      {"short", VoxelType::Int16},
      {"short int", VoxelType::Int16},
      {"signed short", VoxelType::Int16},
      {"signed short int", VoxelType::Int16},
      {"int16", VoxelType::Int16},
      {"int16_t", VoxelType::Int16},
      {"ushort", VoxelType::UInt16},
      {"unsigned short", VoxelType::UInt16},
      {"unsigned short int", VoxelType::UInt16},
      {"uint16", VoxelType::UInt16},
      {"uint16_t", VoxelType::UInt16},
      {"int", VoxelType::Int32},
      {"signed int", VoxelType::Int32},
      {"int32", VoxelType::Int32},
      {"int32_t", VoxelType::Int32},
      {"uint", VoxelType::UInt32},
      {"unsigned int", VoxelType::UInt32},
      {"uint32", VoxelType::UInt32},
      {"uint32_t", VoxelType::UInt32},
      {"longlong", VoxelType::Int64},
      {"long long", VoxelType::Int64},
      {"long long int", VoxelType::Int64},
      {"signed long long", VoxelType::Int64},
      {"signed long long int", VoxelType::Int64},
      {"int64", VoxelType::Int64},
      {"int64_t", VoxelType::Int64},
      {"ulonglong", VoxelType::UInt64},
      {"unsigned long long", VoxelType::UInt64},
      {"unsigned long long int", VoxelType::UInt64},
      {"uint64", VoxelType::UInt64},
      {"uint64_t", VoxelType::UInt64},
      {"float", VoxelType::Float},
      {"double", VoxelType::Double},
  };
  for (const Entry& e : table)
    if (n == e.name) return e.type;
  return std::nullopt;
}

std::optional<VoxelType> metaimage_type(std::string_view name) {
  const std::string n = lower(trim(name));
  if (n == "met_uchar") return VoxelType::UInt8;
  if (n == "met_char") return VoxelType::Int8;
  if (n == "met_ushort") return VoxelType::UInt16;
  if (n == "met_short") return VoxelType::Int16;
  if (n == "met_uint") return VoxelType::UInt32;
  if (n == "met_int") return VoxelType::Int32;
  if (n == "met_ulong_long") return VoxelType::UInt64;
  if (n == "met_long_long") return VoxelType::Int64;
  if (n == "met_float") return VoxelType::Float;
  if (n == "met_double") return VoxelType::Double;
  return std::nullopt;
}

namespace {

template <typename U>
U load(const unsigned char* p, bool swap) {
  U v;
  std::memcpy(&v, p, sizeof v);
  if (swap) {
    if constexpr (sizeof(U) == 2)
      v = __builtin_bswap16(v);
    else if constexpr (sizeof(U) == 4)
      v = __builtin_bswap32(v);
    else
      v = __builtin_bswap64(v);
  }
  return v;
}

[[noreturn]] void bad_voxel(const std::string& path, const std::array<std::size_t, 3>& dims, std::size_t i,
                            double value) {
  std::string what = "voxel " + std::to_string(i);
  if (dims[0] > 0 && dims[1] > 0) {
    const std::size_t x = i % dims[0];
    const std::size_t y = (i / dims[0]) % dims[1];
    const std::size_t z = i / (dims[0] * dims[1]);
    what += " (x=" + std::to_string(x) + ", y=" + std::to_string(y) + ", z=" + std::to_string(z) + ")";
  }
  if (std::isnan(value))
    what += " is NaN";
  else if (std::isinf(value))
    what += value > 0 ? " is +Inf" : " is -Inf";
  else
    what += " is " + std::to_string(value) + ", outside the float range";
  data_error(path, what + " (NaN/Inf voxels are not allowed)");
}

template <typename T, typename U>
void convert_int(const unsigned char* data, std::size_t count, bool swap, float* out) {
  for (std::size_t i = 0; i < count; ++i) {
    const U bits = load<U>(data + i * sizeof(U), swap);
    out[i] = static_cast<float>(std::bit_cast<T>(bits));
  }
}

}  // namespace

std::vector<float> convert_voxels(const unsigned char* data, std::size_t count, VoxelType t, bool big_endian,
                                  const std::string& path, const std::array<std::size_t, 3>& dims, bool check_finite,
                                  std::size_t first_index) {
  std::vector<float> out(count);
  const bool swap = (std::endian::native == std::endian::big) != big_endian;
  switch (t) {
    case VoxelType::UInt8:
      for (std::size_t i = 0; i < count; ++i) out[i] = static_cast<float>(data[i]);
      break;
    case VoxelType::Int8:
      for (std::size_t i = 0; i < count; ++i) out[i] = static_cast<float>(static_cast<std::int8_t>(data[i]));
      break;
    case VoxelType::UInt16:
      convert_int<std::uint16_t, std::uint16_t>(data, count, swap, out.data());
      break;
    case VoxelType::Int16:
      convert_int<std::int16_t, std::uint16_t>(data, count, swap, out.data());
      break;
    case VoxelType::UInt32:
      convert_int<std::uint32_t, std::uint32_t>(data, count, swap, out.data());
      break;
    case VoxelType::Int32:
      convert_int<std::int32_t, std::uint32_t>(data, count, swap, out.data());
      break;
    case VoxelType::UInt64:
      convert_int<std::uint64_t, std::uint64_t>(data, count, swap, out.data());
      break;
    case VoxelType::Int64:
      convert_int<std::int64_t, std::uint64_t>(data, count, swap, out.data());
      break;
    case VoxelType::Float:
      for (std::size_t i = 0; i < count; ++i) {
        const float v = std::bit_cast<float>(load<std::uint32_t>(data + 4 * i, swap));
        if (check_finite && !std::isfinite(v)) bad_voxel(path, dims, first_index + i, static_cast<double>(v));
        out[i] = v;
      }
      break;
    case VoxelType::Double:
      for (std::size_t i = 0; i < count; ++i) {
        const double v = std::bit_cast<double>(load<std::uint64_t>(data + 8 * i, swap));
        if (check_finite && !(std::fabs(v) <= static_cast<double>(std::numeric_limits<float>::max())))
          bad_voxel(path, dims, first_index + i, v);
        out[i] = static_cast<float>(v);
      }
      break;
  }
  return out;
}

void check_finite_floats(const float* values, std::size_t count, const std::string& path,
                         const std::array<std::size_t, 3>& dims, std::size_t first_index) {
  // NaN and ±Inf have every exponent bit set: an integer test over blocks that vectorises,
  // and only a block that fails is searched for its first bad voxel.
  constexpr std::uint32_t kExponent = 0x7f800000u;
  constexpr std::size_t kBlock = 4096;
  for (std::size_t b = 0; b < count; b += kBlock) {
    const std::size_t e = std::min(count, b + kBlock);
    std::uint32_t bad = 0;
    for (std::size_t i = b; i < e; ++i)
      bad |= std::uint32_t((std::bit_cast<std::uint32_t>(values[i]) & kExponent) == kExponent);
    if (bad)
      for (std::size_t i = b; i < e; ++i)
        if (!std::isfinite(values[i])) bad_voxel(path, dims, first_index + i, static_cast<double>(values[i]));
  }
}

void check_finite_values(const std::vector<float>& values, const std::string& path,
                         const std::array<std::size_t, 3>& dims) {
  check_finite_floats(values.data(), values.size(), path, dims);
}

}  // namespace fwvr::io
