#pragma once
// The structure of one DICOM file, checked by fwvr before GDCM reads any of it: GDCM trusts
// the lengths a file states (a private element claiming 0xFFFFFFF0 bytes is allocated) and
// asserts on pixel modules it cannot decode (BitsAllocated 12 over 16-bit data), which
// aborts the process. check_structure walks every element header (nested sequences and
// encapsulated fragments included) against the file's size, reading only the headers and
// the few pixel-module values, and checks the pixel module against the pixel data's length.
// It never allocates what a file claims.
#include <cstdint>
#include <string>

namespace fwvr::dicom {

struct Structure {
  enum class Kind {
    NotDicom,  // no "DICM" at byte 128 and no plausible raw data set: not ours, skipped
    NoImage,   // a DICOM object without pixel data (DICOMDIR, reports): skipped
    Image,     // a DICOM image whose header and pixel module fit the file
  };
  Kind kind = Kind::NotDicom;
  std::string transfer_syntax;  // (0002,0010), "" when the file has no meta group
  bool encapsulated = false;    // compressed pixel data in fragments
  std::uint64_t pixel_bytes = 0;
  unsigned rows = 0, columns = 0, samples = 1, bits_allocated = 0, bits_stored = 0, high_bit = 0,
           pixel_representation = 0;
  std::uint64_t frames = 1;
};

// The structure of the DICOM file at `path` (a regular file; its size read once). Throws
// Error(Data) "<path>: <what>" naming the element (gggg,eeee), its offset and the sizes
// when an element runs past the end of the file or its container, a length is undefined
// where DICOM forbids it, sequences nest deeper than any real object, or the pixel module
// is inconsistent with itself or with the pixel data's length.
Structure check_structure(const std::string& path);

}  // namespace fwvr::dicom
