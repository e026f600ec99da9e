#pragma once
// CRC-32 for any size: the checksum of the stack, cache and stream formats.
#include <cstddef>
#include <cstdint>

namespace fwvr::base {

// zlib's CRC-32 of `size` bytes, continuing `crc` (0 to start), for any size (zlib itself
// takes 32-bit lengths): the checksum of the stack files and of the stream's messages.
std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t size);

}  // namespace fwvr::base
