#include "peers_tools.hpp"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "bench_support.hpp"
#include "fwvr/error.hpp"

namespace fwvr::bench {
namespace {

std::string npy_bytes_header(const std::string& descr, const std::vector<std::size_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += std::to_string(shape[i]) + (shape.size() == 1 || i + 1 < shape.size() ? "," : "");
  s += ")";
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + s + ", }";
  // Version 1.0: magic (6) + version (2) + header length (2) + dict, padded with spaces to a
  // multiple of 64 and ended by a newline.
  std::size_t total = 10 + dict.size() + 1;
  dict += std::string((64 - total % 64) % 64, ' ') + "\n";
  std::string h = "\x93NUMPY";
  h += char(1);
  h += char(0);
  h += char(dict.size() & 0xff);
  h += char((dict.size() >> 8) & 0xff);
  return h + dict;
}

template <typename T>
void write_npy(const std::string& path, const std::string& descr, const T* data, std::size_t count,
               const std::vector<std::size_t>& shape) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorKind::Data, "cannot write " + path);
  std::string h = npy_bytes_header(descr, shape);
  f.write(h.data(), std::streamsize(h.size()));
  f.write(reinterpret_cast<const char*>(data), std::streamsize(count * sizeof(T)));
  if (!f) throw Error(ErrorKind::Data, "write failed: " + path);
}

}  // namespace

void write_mha_float(const std::string& path, const Volume& v) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorKind::Data, "cannot write " + path);
  std::ostringstream h;
  h.precision(17);
  h << "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\n"
    << "TransformMatrix = 1 0 0 0 1 0 0 0 1\n"
    << "Offset = " << v.world(0, 0) << " " << v.world(1, 0) << " " << v.world(2, 0) << "\n"
    << "CenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\n"
    << "ElementSpacing = " << v.spacing[0] << " " << v.spacing[1] << " " << v.spacing[2] << "\n"
    << "DimSize = " << v.dims[0] << " " << v.dims[1] << " " << v.dims[2] << "\n"
    << "ElementType = MET_FLOAT\nElementDataFile = LOCAL\n";
  std::string hs = h.str();
  f.write(hs.data(), std::streamsize(hs.size()));
  f.write(reinterpret_cast<const char*>(v.voxels.data()), std::streamsize(v.voxels.size() * sizeof(float)));
  if (!f) throw Error(ErrorKind::Data, "write failed: " + path);
}

Image read_pfm(const std::string& path, bool bottom_first) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorKind::Data, "cannot read " + path);
  std::string magic;
  int w = 0, h = 0;
  double scale = 0;
  f >> magic >> w >> h >> scale;
  f.get();  // the single whitespace after the scale
  if (magic != "Pf" || w <= 0 || h <= 0 || scale == 0)
    throw Error(ErrorKind::Data, path + ": not a grey PFM (magic '" + magic + "')");
  Image img(w, h);
  f.read(reinterpret_cast<char*>(img.pixels.data()), std::streamsize(img.pixels.size() * sizeof(float)));
  if (!f) throw Error(ErrorKind::Data, path + ": truncated PFM data");
  if (scale > 0) {  // big-endian data: byte-swap each float
    for (float& p : img.pixels) {
      auto* b = reinterpret_cast<unsigned char*>(&p);
      std::swap(b[0], b[3]);
      std::swap(b[1], b[2]);
    }
  }
  if (bottom_first)
    for (int r = 0; r < h / 2; ++r)
      for (int c = 0; c < w; ++c) std::swap(img.at(r, c), img.at(h - 1 - r, c));
  return img;
}

void write_npy_f4(const std::string& path, const std::vector<float>& d, const std::vector<std::size_t>& shape) {
  write_npy(path, "<f4", d.data(), d.size(), shape);
}
void write_npy_f8(const std::string& path, const std::vector<double>& d, const std::vector<std::size_t>& shape) {
  write_npy(path, "<f8", d.data(), d.size(), shape);
}
void write_npy_c8(const std::string& path, const std::vector<std::complex<float>>& d) {
  write_npy(path, "<c8", d.data(), d.size(), {d.size()});
}

ProcessRun run_process(const std::string& command, const std::string& log) {
  ProcessRun r;
  auto t0 = Clock::now();
  int rc = std::system((command + " >>" + shell_quote(log) + " 2>&1").c_str());
  r.wall_ms = ms_since(t0);
  r.status = rc == -1 ? -1 : (WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc));
  return r;
}

bool have_program(const std::string& program) {
  return std::system(("command -v " + shell_quote(program) + " >/dev/null 2>&1").c_str()) == 0;
}

}  // namespace fwvr::bench
