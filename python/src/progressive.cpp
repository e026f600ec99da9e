// fwvr.Progressive (FwvrRenderer, Algorithm 2: one view refined level by level) and
// fwvr.Stack (ViewStack, Algorithm 3: interpolated views from a precomputed stack).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <mutex>

#include "common.hpp"
#include "fwvr/accuracy.hpp"
#include "fwvr/error.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/interp.hpp"

namespace fwvr::py {
namespace {

struct PyProgressive {
  std::shared_ptr<Device> device;
  std::unique_ptr<FwvrRenderer> renderer;
  nb::object volume;  // the Volume (a stack's fingerprint reads its voxels)
  nb::dict plan;
  ImageGeometry started{};
  bool has_view = false;
  std::mutex mutex;
};

struct PyStack {
  nb::object progressive;  // the renderer the stack uses must outlive it
  std::unique_ptr<ViewStack> stack;
};

PyProgressive& progressive_of(const nb::object& p) { return nb::cast<PyProgressive&>(p); }
const Volume& volume_of(PyProgressive& p) { return nb::cast<const PyVolume&>(p.volume).volume; }

nb::object image_of(Image&& image) {
  const auto h = std::size_t(image.height), w = std::size_t(image.width);
  return nb::cast(image_array(std::move(image.pixels), h, w));
}

nb::dict stack_info(const PyStack& s) {
  const StackInfo& i = s.stack->info();
  nb::dict d;
  d["ntheta"] = i.ntheta;
  d["nphi"] = i.nphi;
  d["nodes"] = i.nodes;
  d["levels"] = i.levels;
  d["wavelet"] = i.wavelet;
  d["coef_size"] = i.coef_size;
  d["width"] = i.geometry.width;
  d["height"] = i.geometry.height;
  d["pixel"] = i.geometry.pixel;
  d["bytes"] = i.bytes;
  d["build_ms"] = i.build_ms;
  return d;
}

}  // namespace

void bind_progressive(nb::module_& m) {
  nb::class_<PyProgressive>(
      m, "_Progressive", "Fourier-wavelet volume rendering (Algorithm 2); use fwvr.Progressive, which adds refine().")
      .def(
          "__init__",
          [](PyProgressive* self, nb::object volume, const std::string& wavelet, int levels, bool pyramidal,
             std::optional<double> tol, std::optional<std::string> interp, std::optional<double> pad,
             const PyDevice* device, const std::string& fft) {
            const PyVolume& v = nb::cast<const PyVolume&>(volume);
            if (levels < 0 || levels > 8) fail(ErrorKind::Usage, "levels " + std::to_string(levels) + ": must be 0..8");
            auto dev = device_or_default(device);
            nb::dict plan;
            // Planned as the CLI's precompute and view plan, so their stacks load here and back.
            const SpectrumOptions options =
                planned_options(v.volume, PlanArgs{tol, interp, pad, kInteractiveViews}, dev->info(), plan);
            const FftBackend backend = parse_fft_backend(fft);
            std::unique_ptr<FwvrRenderer> r;
            {
              nb::gil_scoped_release release;
              r = std::make_unique<FwvrRenderer>(*dev, v.volume, options, WaveletOptions{wavelet, levels, pyramidal},
                                                 backend);
            }
            new (self) PyProgressive;
            self->device = std::move(dev);
            self->renderer = std::move(r);
            self->volume = std::move(volume);
            self->plan = plan;
          },
          nb::arg("volume"), nb::kw_only(), nb::arg("wavelet") = "bspline4", nb::arg("levels") = 0,
          nb::arg("pyramidal") = false, nb::arg("tol") = nb::none(), nb::arg("interp") = nb::none(),
          nb::arg("pad") = nb::none(), nb::arg("device").none() = nb::none(), nb::arg("fft") = "auto")
      .def_prop_ro(
          "levels", [](PyProgressive& p) { return p.renderer->levels(); },
          "M: the coarsest level (images exist for M, M-1, ..., 0; level 0 is the FVR image).")
      .def_prop_ro("wavelet", [](PyProgressive& p) { return p.renderer->wavelet(); })
      .def_prop_ro("plan", [](PyProgressive& p) { return p.plan.attr("copy")(); })
      .def(
          "start",
          [](PyProgressive& p, double theta, double phi, const nb::object& size, const nb::object& pixel) {
            const ImageGeometry g = image_geometry(p.renderer->default_geometry(), size, pixel);
            nb::gil_scoped_release release;
            std::lock_guard lock(p.mutex);
            p.renderer->start(View::degrees(theta, phi), g);
            p.started = g;
            p.has_view = true;
          },
          nb::arg("theta"), nb::arg("phi"), nb::arg("size") = nb::none(), nb::arg("pixel") = nb::none(),
          "Slice and Fourier-wavelet decomposition of view (theta, phi) in degrees, kept for image().")
      .def(
          "image",
          [](PyProgressive& p, int level, bool native) {
            Image image;
            {
              nb::gil_scoped_release release;
              std::lock_guard lock(p.mutex);
              if (!p.has_view) fail(ErrorKind::Usage, "Progressive.image: call start() (or refine()) first");
              image = p.renderer->image(level, native);
            }
            return image_of(std::move(image));
          },
          nb::arg("level"), nb::arg("native") = false,
          "The image at level K of the started view: full size (H, W), or native: ceil(W/2^K) x ceil(H/2^K)\n"
          "pixels of 2^K pixel, values kept as line integrals. Coarse to fine reuses the previous level.");

  nb::class_<PyStack>(
      m, "Stack",
      "A precomputed stack of level-M coefficients on an angular grid (Algorithm 3): views in between are\n"
      "interpolated. theta_i = i·dtheta over [0, 180], phi_j = j·dphi over [0, 360) (degrees).")
      .def_static(
          "precompute",
          [](nb::object progressive, double dtheta, double dphi, const nb::object& size, const nb::object& pixel,
             int pole_refine, const nb::object& progress) {
            PyProgressive& p = progressive_of(progressive);
            const ImageGeometry g = image_geometry(p.renderer->default_geometry(), size, pixel);
            StackOptions o;
            o.dtheta_deg = dtheta;
            o.dphi_deg = dphi;
            o.pole_refine = pole_refine;
            ViewStack::Progress report;
            // The callable stays alive in this call's arguments; the library may copy `report`
            // without the GIL, so it holds the borrowed pointer, not a counted reference.
            if (!progress.is_none())
              report = [f = progress.ptr()](int done, int total) {
                nb::gil_scoped_acquire acquire;
                nb::handle callable(f);
                callable(done, total);
              };
            const Volume& volume = volume_of(p);
            std::unique_ptr<ViewStack> s;
            {
              nb::gil_scoped_release release;
              std::lock_guard lock(p.mutex);
              p.has_view = false;
              s = std::make_unique<ViewStack>(ViewStack::build(*p.renderer, volume, g, o, report));
            }
            return new PyStack{std::move(progressive), std::move(s)};
          },
          nb::arg("progressive"), nb::arg("dtheta") = 10.0, nb::arg("dphi") = 10.0, nb::arg("size") = nb::none(),
          nb::arg("pixel") = nb::none(), nb::arg("pole_refine") = 2, nb::arg("progress") = nb::none(),
          nb::rv_policy::take_ownership,
          "Builds the stack for a Progressive's volume at one image geometry (size/pixel as Renderer.render).\n"
          "dtheta must divide 90 and dphi 360 (degrees), else UsageError. progress(done, total) is called per node.")
      .def_static(
          "load",
          [](nb::object progressive, const std::string& path) {
            PyProgressive& p = progressive_of(progressive);
            const Volume& volume = volume_of(p);
            std::unique_ptr<ViewStack> s;
            {
              nb::gil_scoped_release release;
              std::lock_guard lock(p.mutex);
              p.has_view = false;
              s = std::make_unique<ViewStack>(ViewStack::load(*p.renderer, volume, path));
            }
            return new PyStack{std::move(progressive), std::move(s)};
          },
          nb::arg("progressive"), nb::arg("path"), nb::rv_policy::take_ownership,
          "Loads a .fwvs file (the CLI's precompute output) for this Progressive; DataError for a file made\n"
          "for another volume or settings, or a damaged one.")
      .def(
          "save",
          [](PyStack& s, const std::string& path) {
            nb::gil_scoped_release release;
            s.stack->save(path);
          },
          nb::arg("path"), "Writes the stack as .fwvs (atomically).")
      .def(
          "render",
          [](PyStack& s, double theta, double phi, bool native, const std::string& scheme) {
            PyProgressive& p = progressive_of(s.progressive);
            const ViewScheme vs = parse_view_scheme(scheme);
            Image image;
            {
              nb::gil_scoped_release release;
              std::lock_guard lock(p.mutex);
              p.has_view = false;
              image = s.stack->render(View::degrees(theta, phi), native, vs);
            }
            return image_of(std::move(image));
          },
          nb::arg("theta"), nb::arg("phi"), nb::arg("native") = false, nb::arg("scheme") = "bilinear",
          "The interpolated image of view (theta, phi) in degrees at the stack's geometry (float32 (H, W)),\n"
          "or native at level M. scheme: bilinear | cubic | aligned.")
      .def_prop_ro("info", &stack_info, "Grid, levels, geometry, bytes and build time as a dict.");
}

}  // namespace fwvr::py
