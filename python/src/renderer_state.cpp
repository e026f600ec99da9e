// renderer_state.hpp: SpectrumOptions <-> a tuple, field by field.
#include "renderer_state.hpp"

#include <nanobind/stl/string.h>

#include "fwvr/error.hpp"

namespace fwvr::py {
namespace {

constexpr std::size_t kFields = 20;

template <typename T, std::size_t N>
nb::tuple triple(const std::array<T, N>& a) {
  return nb::make_tuple(a[0], a[1], a[2]);
}

template <typename T>
std::array<T, 3> triple_of(const nb::handle& t) {
  return {nb::cast<T>(t[0]), nb::cast<T>(t[1]), nb::cast<T>(t[2])};
}

}  // namespace

nb::tuple options_state(const SpectrumOptions& o) {
  if (o.partition) fail(ErrorKind::Usage, "Renderer: a renderer of a spectrum partition does not pickle");
  nb::list known;
  for (const View& v : o.known_views) known.append(nb::make_tuple(v.theta, v.phi));
  const nb::tuple known_geometry =
      nb::make_tuple(o.known_geometry.width, o.known_geometry.height, o.known_geometry.pixel);
  const nb::object fields[kFields] = {nb::cast(spectrum_kernel_name(o.kernel)),
                                      nb::cast(o.es_beta),
                                      nb::cast(o.deapodize),
                                      nb::cast(o.prefilter),
                                      nb::cast(o.tolerance),
                                      nb::cast(o.plan_kernel),
                                      nb::cast(o.plan_pad),
                                      nb::cast(o.expected_views),
                                      nb::cast(o.mask_shadow),
                                      nb::cast(o.taper_planes),
                                      nb::cast(o.crop),
                                      nb::cast(o.crop_threshold),
                                      nb::cast(o.pad),
                                      triple(o.pad_axes),
                                      nb::cast(o.cubic_padding),
                                      nb::cast(precision_name(o.precision)),
                                      triple(o.quant_block),
                                      nb::tuple(known),
                                      known_geometry,
                                      nb::cast(o.max_memory)};
  nb::list out;
  for (const nb::object& f : fields) out.append(f);
  return nb::tuple(out);
}

SpectrumOptions options_from_state(const nb::handle& state) {
  const nb::tuple t = nb::cast<nb::tuple>(state);
  if (nb::len(t) != kFields) fail(ErrorKind::Usage, "Renderer: a pickle of another fwvr version (its options)");
  SpectrumOptions o;
  o.kernel = parse_spectrum_kernel(nb::cast<std::string>(t[0]));
  o.es_beta = nb::cast<double>(t[1]);
  o.deapodize = nb::cast<bool>(t[2]);
  o.prefilter = nb::cast<bool>(t[3]);
  o.tolerance = nb::cast<double>(t[4]);
  o.plan_kernel = nb::cast<bool>(t[5]);
  o.plan_pad = nb::cast<bool>(t[6]);
  o.expected_views = nb::cast<double>(t[7]);
  o.mask_shadow = nb::cast<bool>(t[8]);
  o.taper_planes = nb::cast<int>(t[9]);
  o.crop = nb::cast<bool>(t[10]);
  o.crop_threshold = nb::cast<float>(t[11]);
  o.pad = nb::cast<double>(t[12]);
  o.pad_axes = triple_of<double>(t[13]);
  o.cubic_padding = nb::cast<bool>(t[14]);
  o.precision = parse_precision(nb::cast<std::string>(t[15]));
  o.quant_block = triple_of<int>(t[16]);
  for (const nb::handle& v : nb::cast<nb::tuple>(t[17]))
    o.known_views.emplace_back(nb::cast<double>(v[0]), nb::cast<double>(v[1]));
  o.known_geometry = ImageGeometry{nb::cast<int>(t[18][0]), nb::cast<int>(t[18][1]), nb::cast<double>(t[18][2])};
  if (!t[19].is_none()) o.max_memory = nb::cast<std::size_t>(t[19]);
  return o;
}

}  // namespace fwvr::py
