// load_volume_file: dispatch on the file extension.
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "io/io_util.hpp"

namespace fwvr {

Volume load_volume_file(const std::string& path, const RawOptions& raw) {
  const std::string ext = io::extension_lower(path);
  const bool header_format = ext == ".nrrd" || ext == ".nhdr" || ext == ".mhd" || ext == ".mha" || ext == ".npy";
  const bool raw_options = raw.dims || raw.type || raw.spacing || raw.big_endian || raw.header_bytes != 0;
  if (header_format && raw_options)
    io::usage_error(path, "RawOptions apply only to headerless raw files; this file has a header");
  if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path);
  if (ext == ".mhd" || ext == ".mha") return read_metaimage(path);
  if (ext == ".npy") return read_npy_volume(path);
  // .raw, .raw.gz, or any other file described by --dims and --type.
  if (ext == ".raw" || io::has_suffix_ci(path, ".raw.gz") || raw_options) return read_raw(path, raw);
  io::usage_error(path, "unknown volume format " + io::quote(ext.empty() ? path : ext) +
                            " (expected .nrrd, .nhdr, .mhd, .mha, .npy, or .raw[.gz] with RawOptions::dims and RawOptions::type)");
}

}  // namespace fwvr
