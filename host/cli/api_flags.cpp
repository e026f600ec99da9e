#include "cli/api_flags.hpp"

#include <array>
#include <string_view>
#include <utility>

namespace fwvr::cli {
namespace {

// Longer names first where one is a prefix of another (SpectrumOptions::precision/pad).
constexpr std::array<std::pair<std::string_view, std::string_view>, 29> kApiToFlag{{
    {"SpectrumOptions::precision/pad", "--precision/--pad"},
    {"SpectrumOptions::pad_axes", "--pad"},
    {"SpectrumOptions::tolerance", "--tol"},
    {"SpectrumOptions::expected_views", "--views"},
    {"SpectrumOptions::max_memory", "--max-memory"},
    {"RawOptions apply", "--dims/--type/--spacing/--endian apply"},
    {"SpectrumOptions::precision", "--precision"},
    {"SpectrumOptions::pad", "--pad"},
    {"SpectrumOptions::kernel", "--kernel"},
    {"SpectrumOptions::crop", "--crop auto"},
    {"SpectrumOptions::taper_planes", "--taper"},
    {"FftBackend", "--fft"},
    {"ImageGeometry::size", "--size"},
    {"ImageGeometry::pixel", "--pixel"},
    {"View::theta", "--theta"},
    {"View::phi", "--phi"},
    {"RaycastOptions::step", "--step"},
    {"WaveletOptions::levels", "--levels"},
    {"FwvrRenderer::image level", "--level"},
    {"ViewScheme", "--view-interp"},
    {"StackOptions::dtheta_deg", "--dtheta"},
    {"StackOptions::dphi_deg", "--dphi"},
    {"StackOptions::pole_refine", "--pole-refine"},
    {"StreamServerOptions::max_clients", "--max-clients"},
    {"RawOptions::dims", "--dims"},
    {"RawOptions::spacing", "--spacing"},
    {"RawOptions::type", "--type"},
    {"WaveletOptions::wavelet", "--wavelet"},
    {"ValueMapping", "--values"},
}};

}  // namespace

std::string in_cli_terms(std::string message) {
  for (const auto& [api, flag] : kApiToFlag) {
    for (std::size_t at = message.find(api); at != std::string::npos; at = message.find(api, at + flag.size()))
      message.replace(at, api.size(), flag);
  }
  return message;
}

}  // namespace fwvr::cli
