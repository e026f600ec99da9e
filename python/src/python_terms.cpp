// python_terms.hpp: C++ option names → the Python keywords that set them.
#include "python_terms.hpp"

#include <utility>

namespace fwvr::py {

std::string in_python_terms(std::string message) {
  // Longest names first: "SpectrumOptions::pad_axes" before "SpectrumOptions::pad".
  static const std::pair<const char*, const char*> kNames[] = {
      {"SpectrumOptions::known_geometry.pixel", "known_pixel"},
      {"SpectrumOptions::known_geometry size", "known_size"},
      {"SpectrumOptions::known_geometry", "known_size/known_pixel"},
      {"SpectrumOptions::known_views", "known_views"},
      {"SpectrumOptions::tolerance", "tol"},
      {"SpectrumOptions::expected_views", "expected_views"},
      {"SpectrumOptions::max_memory", "max_memory"},
      {"SpectrumOptions::interp", "kernel"},
      {"SpectrumOptions::kernel", "kernel"},
      {"SpectrumOptions::pad_axes", "pad"},
      {"SpectrumOptions::pad", "pad"},
      {"SpectrumOptions::precision", "precision"},
      {"SpectrumOptions::crop", "crop"},
      {"SpectrumOptions::taper_planes", "taper"},
      {"SpectrumOptions::es_beta", "the ES kernel's beta"},
      {"WaveletOptions::levels", "levels"},
      {"WaveletOptions::wavelet", "wavelet"},
      {"StackOptions::dtheta_deg", "dtheta"},
      {"StackOptions::dphi_deg", "dphi"},
      {"View::theta", "theta"},
      {"View::phi", "phi"},
      {"View::isocenter", "isocenter"},
      {"View::basis", "rotation"},
      {"ImageGeometry::pixel", "pixel"},
      {"ImageGeometry::size", "size"},
      {"RawOptions::dims X,Y,Z", "dims=(Nx, Ny, Nz) and dtype="},
      {"RawOptions::dims", "dims"},
      {"RawOptions::type", "dtype"},
      {"RawOptions::spacing", "spacing"},
      {"RawOptions apply", "dims=, dtype= and header_bytes= apply"},
      {"FftBackend", "fft"},
      {"known_views at known_geometry", "known_views at known_size/known_pixel"},
      {"FvrRenderer::render_many", "Renderer.render_many"},
      {"FvrRenderer::render_to", "Renderer.render"},
      {"FvrRenderer", "Renderer"},
  };
  for (const auto& [cpp, python] : kNames) {
    const std::string from = cpp;
    for (std::size_t at = message.find(from); at != std::string::npos; at = message.find(from, at)) {
      message.replace(at, from.size(), python);
      at += std::string(python).size();
    }
  }
  return message;
}

}  // namespace fwvr::py
