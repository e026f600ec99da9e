// fwvr.Renderer: FvrRenderer (Algorithm 1) for one view, or a batch through the library's
// pipelined render_many, images straight into NumPy arrays; the GIL is released while the
// library works, so renderers on other threads overlap.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <algorithm>
#include <chrono>
#include <mutex>

#include "common.hpp"
#include "fwvr/error.hpp"

namespace fwvr::py {
namespace {

using Batch = nb::ndarray<float, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

struct PyRenderer {
  std::shared_ptr<Device> device;
  std::unique_ptr<FvrRenderer> renderer;
  nb::dict plan;
  FrameTimes last{};
  double batch_ms = 0;
  std::size_t batch_views = 0;
  ObjectLock mutex;  // one call at a time per renderer (its slice buffers are its own)
};

View view_of(double theta, double phi) { return View::degrees(theta, phi); }

// isocenter: None or (x, y, z), world LPS: the image centre's ray passes through it.
std::optional<Vec3> isocenter_of(const nb::object& iso) {
  if (iso.is_none()) return std::nullopt;
  if (!nb::hasattr(iso, "__len__") || nb::len(iso) != 3)
    fail(ErrorKind::Usage, "isocenter must be three numbers (x, y, z), world LPS");
  Vec3 c{};
  if (nb::isinstance<nb::str>(iso)) throw nb::type_error("isocenter: expected three numbers (x, y, z), got str");
  for (int a = 0; a < 3; ++a) c[a] = number(iso[a], "isocenter");
  return c;  // finiteness: the library's validate_view refuses the rest by name
}

// The view of render(): (theta, phi) in degrees, or a named patient view (the CLI's --view), and
// the isocentre.
View world_view(const nb::object& theta, const nb::object& phi, const std::optional<std::string>& name,
                const nb::object& iso) {
  View v;
  if (name) {
    if (!theta.is_none() || !phi.is_none())
      fail(ErrorKind::Usage, "render: view='" + *name + "': give either view or theta/phi, not both");
    const std::optional<View> named = named_view(*name);
    if (!named) fail(ErrorKind::Usage, "render: view '" + *name + "': unknown (AP, PA, LL, RL, SI or IS)");
    v = *named;
  } else {
    if (theta.is_none() || phi.is_none()) fail(ErrorKind::Usage, "render: give theta and phi (degrees), or view");
    v = view_of(number(theta, "theta"), number(phi, "phi"));
  }
  v.isocenter = isocenter_of(iso);
  return v;
}

// views: a sequence of (theta, phi) pairs in degrees, or an (N, 2) array.
std::vector<View> views_of(const nb::handle& views) {
  nb::module_ np = nb::module_::import_("numpy");
  nb::object a = np.attr("asarray")(views, "dtype"_a = np.attr("float64"));
  const long ndim = nb::cast<long>(a.attr("ndim"));
  const nb::tuple shape = nb::cast<nb::tuple>(a.attr("shape"));
  if (ndim != 2 || nb::cast<long>(shape[1]) != 2)
    fail(ErrorKind::Usage, "views must be (theta, phi) pairs in degrees, shape (N, 2)");
  a = np.attr("ascontiguousarray")(a);
  auto pairs = nb::cast<nb::ndarray<const double, nb::ndim<2>, nb::c_contig>>(a);
  std::vector<View> out;
  for (std::size_t i = 0; i < pairs.shape(0); ++i) out.push_back(view_of(pairs(i, 0), pairs(i, 1)));
  return out;
}

nb::dict timings(PyRenderer& r) {
  nb::dict out;
  out["preprocess"] = times_dict(stage_times(r.renderer->preprocess_times()));
  const SetupTimes s = r.renderer->setup_times();
  nb::dict setup;
  setup["programs_ms"] = s.programs_ms;
  setup["fft_plans_ms"] = s.fft_plans_ms;
  out["setup"] = setup;
  out["last_frame"] = times_dict(stage_times(r.last));
  out["last_batch_ms"] = r.batch_ms;
  out["last_batch_views"] = r.batch_views;
  return out;
}

}  // namespace

void bind_renderer(nb::module_& m) {
  nb::class_<PyRenderer>(
      m, "Renderer",
      "Fourier volume rendering (Algorithm 1), a plan in the FFTW sense: built once per volume (padding,\n"
      "deapodisation, 3-D FFT, upload), then any number of views.\n\n"
      "Renderer(volume, tol=None, kernel=None, pad=None, device=None, views=1, fft='auto', taper=0,\n"
      "         crop=False, precision='float32') plans as the CLI's render does:\n"
      "  tol     target relative L2 error of the images (default 1e-3); with kernel and/or pad None the\n"
      "          planner picks the cheapest kernel / padding predicted to meet it (see .plan).\n"
      "  kernel  the spectrum kernel: nearest|trilinear|keys|bspline3|es4|es6|es8 (interp= is its\n"
      "          deprecated spelling); pad: zero-padding fraction per axis (0..4).\n"
      "  views   views expected per preprocessing (the plan amortises preprocessing over them).\n"
      "  max_memory  memory budget of the plan: bytes or '300M', '2G' (powers of 1024); default half of the\n"
      "          available host memory. The plan is the cheapest meeting tol within it; plan['budget_note']\n"
      "          says what it gave up, and a budget nothing fits raises DataError.\n"
      "  known_views  (theta, phi) pairs in degrees (or an (N, 2) array) rendered at known_size /\n"
      "          known_pixel (the render() defaults otherwise): the spectrum is built only where their\n"
      "          slices read it (one view: a few percent of it) and render() accepts only those view\n"
      "          planes (any isocenter) on that slice grid (same pixel, a size within it); images equal the\n"
      "          whole spectrum's to float rounding (rel L2 <= 1e-6).\n"
      "Images are line integrals in world units (docs/contract.md): view (theta, phi) in DEGREES, ray direction\n"
      "d = (sin t cos p, sin t sin p, cos t), image columns along u = (-sin p, cos p, 0), rows along\n"
      "v = u x d; pixel (r, c) is the ray through ((c-(W-1)/2)u + (r-(H-1)/2)v)·pixel. Outside the\n"
      "volume's shadow pixels are 0. d, u, v are WORLD (LPS) directions: the volume's direction matrix\n"
      "is folded into the view, and the image centre's ray passes through the isocentre (default: the\n"
      "volume's world centre). Errors: UsageError, DataError, DeviceError.")
      .def(
          "__init__",
          [](PyRenderer* self, const PyVolume& volume, std::optional<double> tol, std::optional<std::string> kernel,
             std::optional<double> pad, const PyDevice* device, double views, const std::string& fft, int taper,
             bool crop, const std::string& precision, const nb::object& known_views, const nb::object& known_size,
             const nb::object& known_pixel, std::optional<std::string> interp, const nb::object& max_memory) {
            auto dev = device_or_default(device);
            nb::dict plan;
            PlanArgs args{tol, kernel_argument(kernel, interp), pad, views, taper, crop, precision};
            args.max_memory = memory_argument(max_memory);
            SpectrumOptions options = planned_options(volume.volume, args, dev->info(), plan);
            if (!known_views.is_none()) {
              options.known_views = views_of(known_views);
              options.known_geometry = image_geometry(default_image_geometry(volume.volume.dims, volume.volume.spacing),
                                                      known_size, known_pixel);
            }
            const FftBackend backend = parse_fft_backend(fft);
            std::unique_ptr<FvrRenderer> r;
            {
              nb::gil_scoped_release release;
              r = std::make_unique<FvrRenderer>(*dev, volume.volume, options, backend);
            }
            plan["fft"] = fft_backend_name(r->fft_backend());
            const SpectrumGeometry& g = r->spectrum();
            plan["spectrum_padded"] = nb::make_tuple(g.padded[0], g.padded[1], g.padded[2]);
            plan["spectrum_bytes"] = g.device_bytes();
            plan["bins_built"] = r->bins_built();
            new (self) PyRenderer;
            self->device = std::move(dev);
            self->renderer = std::move(r);
            self->plan = plan;
          },
          nb::arg("volume"), nb::kw_only(), nb::arg("tol") = nb::none(), nb::arg("kernel") = nb::none(),
          nb::arg("pad") = nb::none(), nb::arg("device").none() = nb::none(), nb::arg("views") = 1.0,
          nb::arg("fft") = "auto", nb::arg("taper") = 0, nb::arg("crop") = false, nb::arg("precision") = "float32",
          nb::arg("known_views") = nb::none(), nb::arg("known_size") = nb::none(), nb::arg("known_pixel") = nb::none(),
          nb::arg("interp") = nb::none(), nb::arg("max_memory") = nb::none())
      .def(
          "render",
          [](PyRenderer& r, const nb::object& theta, const nb::object& phi, const nb::object& size,
             const nb::object& pixel, const std::optional<std::string>& name, const nb::object& iso) {
            const View view = world_view(theta, phi, name, iso);
            const ImageGeometry g = image_geometry(r.renderer->default_geometry(), size, pixel);
            Image image;
            {
              nb::gil_scoped_release release;
              ObjectLock::Hold lock(r.mutex, "Renderer");
              image = r.renderer->render(view, g, &r.last);
            }
            return image_array(std::move(image.pixels), std::size_t(g.height), std::size_t(g.width));
          },
          nb::arg("theta") = nb::none(), nb::arg("phi") = nb::none(), nb::arg("size") = nb::none(),
          nb::arg("pixel") = nb::none(), nb::kw_only(), nb::arg("view") = nb::none(), nb::arg("isocenter") = nb::none(),
          "The image of view (theta, phi) in degrees, world (LPS) directions: float32 (H, W), line integrals in\n"
          "world units. view: a named patient view instead of theta/phi, 'AP', 'PA', 'LL', 'RL', 'SI' or 'IS'\n"
          "(the CLI's --view; docs/geometry.md). isocenter: (x, y, z) world point the image centre's ray\n"
          "passes through (default: the volume's world centre).\n"
          "size: W or (W, H) pixels; pixel: world units per pixel. Default: W = H = ceil(|volume diagonal| / "
          "pixel),\npixel = the smallest spacing (no view clipped); a pixel alone keeps that field of view.")
      .def(
          "render_many",
          [](PyRenderer& r, const nb::handle& views, const nb::object& size, const nb::object& pixel,
             const nb::object& out, const nb::object& iso) {
            std::vector<View> list = views_of(views);
            const std::optional<Vec3> centre = isocenter_of(iso);
            for (View& v : list) v.isocenter = centre;
            const ImageGeometry g = image_geometry(r.renderer->default_geometry(), size, pixel);
            const std::size_t n = list.size(), h = std::size_t(g.height), w = std::size_t(g.width);
            nb::object result;
            float* dst = nullptr;
            if (out.is_none()) {
              nb::module_ np = nb::module_::import_("numpy");
              result = np.attr("empty")(nb::make_tuple(n, h, w), "dtype"_a = np.attr("float32"));
            } else {
              result = out;
            }
            Batch batch;
            if (!nb::try_cast<Batch>(result, batch, false))
              fail(ErrorKind::Usage,
                   "render_many: out must be a writable C-contiguous float32 array of shape (N, H, W)");
            if (batch.shape(0) != n || batch.shape(1) != h || batch.shape(2) != w)
              fail(ErrorKind::Usage, "render_many: out has shape (" + std::to_string(batch.shape(0)) + ", " +
                                         std::to_string(batch.shape(1)) + ", " + std::to_string(batch.shape(2)) +
                                         "), the views need (" + std::to_string(n) + ", " + std::to_string(h) + ", " +
                                         std::to_string(w) + ")");
            dst = batch.data();
            // The batch in runs of views on this (the main) thread, with Python's signal check
            // between runs: Ctrl-C raises KeyboardInterrupt within about kRunMs instead of when
            // the whole batch ends (the batch's sink runs on a worker thread, where
            // PyErr_CheckSignals sees no signal). A run's images are the whole batch's: each
            // view is rendered on its own.
            constexpr double kRunMs = 100;
            std::size_t done = 0, run = 4;
            double total_ms = 0;
            while (done < n) {
              const std::size_t take = std::min(run, n - done);
              const std::vector<View> part(list.begin() + std::ptrdiff_t(done),
                                           list.begin() + std::ptrdiff_t(done + take));
              double ms = 0;
              {
                nb::gil_scoped_release release;
                ObjectLock::Hold lock(r.mutex, "Renderer");
                const auto t0 = std::chrono::steady_clock::now();
                r.renderer->render_many(part, g, dst + done * h * w,
                                        [&r](std::size_t, const ImageRef&, const FrameTimes& t) { r.last = t; });
                ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
              }
              done += take;
              total_ms += ms;
              if (PyErr_CheckSignals() != 0) throw nb::python_error();
              // The next run sized to take about kRunMs at this run's pace (at most 4x longer).
              const double per_view = ms / double(take);
              run = std::clamp<std::size_t>(std::size_t(kRunMs / std::max(per_view, 1e-3)), 1, 4 * take);
            }
            r.batch_ms = total_ms;
            r.batch_views = n;
            return result;
          },
          nb::arg("views"), nb::arg("size") = nb::none(), nb::arg("pixel") = nb::none(), nb::arg("out") = nb::none(),
          nb::kw_only(), nb::arg("isocenter") = nb::none(),
          "Many views through the library's pipelined batch (FvrRenderer::render_many): views is a sequence of\n"
          "(theta, phi) pairs in degrees or an (N, 2) array; returns float32 (N, H, W), image i = render(*views[i]).\n"
          "out: an (N, H, W) C-contiguous float32 array filled in place (and returned). isocenter: (x, y, z)\n"
          "world, shared by all views. Named views: pass their (theta, phi), fwvr.named_view(name).")
      .def(
          "geometry",
          [](PyRenderer& r, const nb::object& size, const nb::object& pixel) {
            const ImageGeometry g = image_geometry(r.renderer->default_geometry(), size, pixel);
            nb::dict d;
            d["width"] = g.width;
            d["height"] = g.height;
            d["pixel"] = g.pixel;
            return d;
          },
          nb::arg("size") = nb::none(), nb::arg("pixel") = nb::none(),
          "The image geometry render() uses for these arguments: {'width', 'height', 'pixel'}.")
      .def_prop_ro(
          "plan", [](PyRenderer& r) { return r.plan.attr("copy")(); },
          "The plan as a dict (the CLI's --json 'plan'): kernel, padding, predicted error, FFT backend...")
      .def_prop_ro("timings", &timings,
                   "Milliseconds as a dict: preprocess stages, setup (programs, FFT plans), the last frame's stages,\n"
                   "and the last render_many's wall time and view count.")
      .def_prop_ro("device", [](PyRenderer& r) { return r.device->info().name; });
  m.def(
      "named_view",
      [](const std::string& name) {
        const std::optional<View> v = named_view(name);
        if (!v) fail(ErrorKind::Usage, "named_view '" + name + "': unknown (AP, PA, LL, RL, SI or IS)");
        constexpr double kDeg = 180.0 / 3.14159265358979323846;
        return nb::make_tuple(v->theta * kDeg, v->phi * kDeg);
      },
      nb::arg("name"),
      "(theta, phi) in degrees of a named patient view, 'AP', 'PA', 'LL', 'RL', 'SI' or 'IS' (world LPS;\n"
      "docs/geometry.md), for render_many's view lists.");
}

}  // namespace fwvr::py
