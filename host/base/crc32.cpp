#include "base/crc32.hpp"

#include <zlib.h>
#include <algorithm>

namespace fwvr::base {

std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const Bytef*>(data);
  uLong c = crc;
  for (std::size_t done = 0; done < size;) {
    const std::size_t n = std::min<std::size_t>(size - done, std::size_t(1) << 30);
    c = crc32(c, bytes + done, uInt(n));
    done += n;
  }
  return std::uint32_t(c);
}

}  // namespace fwvr::base
