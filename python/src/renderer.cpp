// fwvr.Renderer: FvrRenderer (Algorithm 1) for one view, or a batch through the library's
// pipelined render_many, images straight into NumPy arrays; the GIL is released while the
// library works, so renderers on other threads overlap.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <mutex>

#include "common.hpp"
#include "fwvr/error.hpp"
#include "poses.hpp"
#include "renderer_state.hpp"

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
  // What a pickle carries (renderer_state.hpp): the Volume, the planned options, the FFT backend
  // asked for and the device selector ("" = the default device).
  nb::object volume;
  SpectrumOptions options;
  FftBackend backend = FftBackend::automatic;
  std::string selector;
};

// Builds the renderer into `self` (uninitialised memory) from planned options.
void build(PyRenderer* self, nb::object volume, std::shared_ptr<Device> dev, std::string selector,
           const SpectrumOptions& options, FftBackend backend, nb::dict plan) {
  const PyVolume& v = nb::cast<const PyVolume&>(volume);
  std::unique_ptr<FvrRenderer> r;
  {
    nb::gil_scoped_release release;
    r = std::make_unique<FvrRenderer>(*dev, v.volume, options, backend);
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
  self->volume = std::move(volume);
  self->options = options;
  self->backend = backend;
  self->selector = std::move(selector);
}

// display: 'detector' (the library's images) or 'source' (columns mirrored); see docs/python.md.
bool mirrored(const std::string& display, const std::string& what) {
  if (display == "detector") return false;
  if (display == "source") return true;
  fail(ErrorKind::Usage, what + ": display='" + display + "' is unknown (expected 'detector' or 'source')");
}

void mirror_columns(float* image, std::size_t h, std::size_t w) {
  for (std::size_t r = 0; r < h; ++r) std::reverse(image + r * w, image + (r + 1) * w);
}

// Line integrals that are all <= 0 with some < 0 come from values that are not attenuations
// (CT numbers in HU taken as they are): DataError saying how to map them.
void require_attenuation_image(const float* image, std::size_t n, const PyRenderer& r, const std::string& what) {
  if (n == 0) return;
  float lo = image[0], hi = image[0];
  for (std::size_t i = 1; i < n; ++i) lo = std::min(lo, image[i]), hi = std::max(hi, image[i]);
  if (!(hi <= 0.0f && lo < 0.0f)) return;
  const std::string map = nb::cast<const PyVolume&>(r.volume).value_map;
  auto shortest = [](float x) {  // 6 significant digits, as NumPy prints float32: -24005.0, 0.0
    char text[32];
    std::snprintf(text, sizeof text, "%.6g", double(x));
    std::string s = text;
    return s.find_first_of(".e") == std::string::npos ? s + ".0" : s;
  };
  fail(ErrorKind::Data, what + ": every line integral is <= 0 (min " + shortest(lo) + ", max " + shortest(hi) +
                            "): the volume's values (values='" + map +
                            "') are not attenuations; CT numbers in Hounsfield units need values='hu' "
                            "(mu = max(0, (HU+1000)/1000)), other scales values='window:LO,HI'");
}

// The view of render(): (theta, phi) in degrees, a named patient view (the CLI's --view), or a
// rotation / quaternion / rotation vector / rigid pose (poses.hpp), and the isocentre.
View world_view(const nb::object& theta, const nb::object& phi, const std::optional<std::string>& name,
                const nb::object& iso, const nb::object& rotation, const nb::object& quaternion,
                const nb::object& rotvec, const nb::object& pose) {
  const std::optional<View> posed = single_pose_view(rotation, quaternion, rotvec, pose, iso);
  if (posed) {
    if (name || !theta.is_none() || !phi.is_none())
      fail(ErrorKind::Usage, "render: give theta/phi, view, or one of rotation/quaternion/rotvec/pose, not several");
    return *posed;
  }
  View v;
  if (name) {
    if (!theta.is_none() || !phi.is_none())
      fail(ErrorKind::Usage, "render: view='" + *name + "': give either view or theta/phi, not both");
    const std::optional<View> named = named_view(*name);
    if (!named) fail(ErrorKind::Usage, "render: view '" + *name + "': unknown (AP, PA, LL, RL, SI or IS)");
    v = *named;
  } else {
    if (theta.is_none() || phi.is_none())
      fail(ErrorKind::Usage, "render: give theta and phi (degrees), view, or one of rotation/quaternion/rotvec/pose");
    v = angle_view(number(theta, "theta"), number(phi, "phi"), "render: ");
  }
  v.isocenter = isocenter_of(iso, "render: isocenter");
  return v;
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
      "Renderer(volume, tol=None, kernel=None, pad=None, device=None, expected_views=1, fft='auto',\n"
      "         taper=0, crop=False, precision='float32') plans as the CLI's render does:\n"
      "  tol     target relative L2 error of the images (default 1e-3); with kernel and/or pad None the\n"
      "          planner picks the cheapest kernel / padding predicted to meet it (see .plan).\n"
      "  kernel  the spectrum kernel: nearest|trilinear|keys|bspline3|es4|es6|es8 (interp= is its\n"
      "          deprecated spelling); pad: zero-padding fraction per axis (0..4).\n"
      "  expected_views  views expected per preprocessing (the plan amortises preprocessing over them;\n"
      "          views= is its deprecated spelling).\n"
      "  max_memory  memory budget of the plan: bytes or '300M', '2G' (powers of 1024); default half of the\n"
      "          available host memory. The plan is the cheapest meeting tol within it; plan['budget_note']\n"
      "          says what it gave up, and a budget nothing fits raises DataError.\n"
      "  known_views  (theta, phi) pairs in degrees (or an (N, 2) array) rendered at known_size /\n"
      "          known_pixel (the render() defaults otherwise): the spectrum is built only where their\n"
      "          slices read it (one view: a few percent of it) and render() accepts only those view\n"
      "          planes (any isocenter) on that slice grid (same pixel, a size within it); images equal the\n"
      "          whole spectrum's to float rounding (rel L2 <= 1e-6).\n"
      "Images are line integrals in world units (docs/python.md): view (theta, phi) in DEGREES, ray direction\n"
      "d = (sin t cos p, sin t sin p, cos t), image columns along u = (-sin p, cos p, 0), rows along\n"
      "v = u x d; pixel (r, c) is the ray through ((c-(W-1)/2)u + (r-(H-1)/2)v)·pixel. Outside the\n"
      "volume's shadow pixels are 0. d, u, v are WORLD (LPS) directions: the volume's direction matrix\n"
      "is folded into the view, and the image centre's ray passes through the isocentre (default: the\n"
      "volume's world centre).\n"
      "A Renderer keeps its Volume and pickles as the Volume and the plan's settings: unpickling rebuilds it\n"
      "(on the default device, or one opened with the same selector), and its images are bit-identical\n"
      "on the same kind of device and FFTW planner (FWVR_FFTW_PLANNER). In a process forked after OpenCL\n"
      "was initialised every call raises DeviceError: use the 'spawn' start method.\n"
      "Errors: UsageError, DataError, DeviceError.")
      .def(
          "__init__",
          [](PyRenderer* self, nb::object volume, std::optional<double> tol, std::optional<std::string> kernel,
             std::optional<double> pad, const PyDevice* device, std::optional<double> expected_views,
             const std::string& fft, int taper, bool crop, const std::string& precision, const nb::object& known_views,
             const nb::object& known_size, const nb::object& known_pixel, std::optional<std::string> interp,
             std::optional<double> views, const nb::object& max_memory) {
            const PyVolume& vol = nb::cast<const PyVolume&>(volume);
            if (views) {
              if (expected_views)
                throw nb::type_error("give expected_views= alone (views= is its deprecated spelling)");
              if (PyErr_WarnEx(PyExc_DeprecationWarning,
                               "Renderer(views=N) is deprecated: use expected_views=N (render_many's views= is the "
                               "list of views)",
                               1) != 0)
                throw nb::python_error();
              expected_views = views;
            }
            auto dev = device_or_default(device);
            nb::dict plan;
            PlanArgs args{tol,      kernel_argument(kernel, interp), pad, expected_views.value_or(1.0), taper, crop,
                          precision};
            args.max_memory = memory_argument(max_memory);
            SpectrumOptions options = planned_options(vol.volume, args, dev->info(), plan);
            plan["values"] = vol.value_map;
            plan["values_rule"] = vol.value_rule;
            if (!known_views.is_none()) {
              options.known_views = angle_views(known_views, "Renderer: known_views");
              options.known_geometry =
                  image_geometry(default_image_geometry(vol.volume.dims, vol.volume.spacing), known_size, known_pixel);
            }
            build(self, std::move(volume), std::move(dev), device ? device->selector : std::string(), options,
                  parse_fft_backend(fft), plan);
          },
          nb::arg("volume"), nb::kw_only(), nb::arg("tol") = nb::none(), nb::arg("kernel") = nb::none(),
          nb::arg("pad") = nb::none(), nb::arg("device").none() = nb::none(), nb::arg("expected_views") = nb::none(),
          nb::arg("fft") = "auto", nb::arg("taper") = 0, nb::arg("crop") = false, nb::arg("precision") = "float32",
          nb::arg("known_views") = nb::none(), nb::arg("known_size") = nb::none(), nb::arg("known_pixel") = nb::none(),
          nb::arg("interp") = nb::none(), nb::arg("views") = nb::none(), nb::arg("max_memory") = nb::none())
      .def("__getstate__",
           [](const PyRenderer& r) {
             return nb::make_tuple(kRendererStateVersion, r.volume, options_state(r.options),
                                   fft_backend_name(r.backend), r.selector, r.plan);
           })
      .def("__setstate__",
           [](PyRenderer* self, const nb::tuple& state) {
             if (nb::len(state) != 6 || nb::cast<int>(state[0]) != kRendererStateVersion)
               fail(ErrorKind::Usage, "Renderer: a pickle of another fwvr version (state version " +
                                          nb::cast<std::string>(nb::repr(state[0])) + ")");
             nb::object volume = nb::borrow(state[1]);
             (void)nb::cast<const PyVolume&>(volume);
             const std::string selector = nb::cast<std::string>(state[4]);
             std::shared_ptr<Device> dev;
             if (selector.empty()) {
               dev = device_or_default(nullptr);
             } else {
               require_opencl_usable("Device");
               note_opencl_use();
               dev = std::make_shared<Device>(Device::open(selector));
             }
             nb::dict plan = nb::cast<nb::dict>(nb::cast<nb::dict>(state[5]).attr("copy")());
             build(self, std::move(volume), std::move(dev), selector, options_from_state(state[2]),
                   parse_fft_backend(nb::cast<std::string>(state[3])), plan);
           })
      .def(
          "render",
          [](PyRenderer& r, const nb::object& theta, const nb::object& phi, const nb::object& size,
             const nb::object& pixel, const std::optional<std::string>& name, const nb::object& iso,
             const nb::object& rotation, const nb::object& quaternion, const nb::object& rotvec, const nb::object& pose,
             const std::string& display) {
            const bool mirror = mirrored(display, "render");
            const View view = world_view(theta, phi, name, iso, rotation, quaternion, rotvec, pose);
            const ImageGeometry g = image_geometry(r.renderer->default_geometry(), size, pixel);
            Image image;
            {
              nb::gil_scoped_release release;
              ObjectLock::Hold lock(r.mutex, "Renderer");
              image = r.renderer->render(view, g, &r.last);
            }
            const std::size_t h = std::size_t(g.height), w = std::size_t(g.width);
            require_attenuation_image(image.pixels.data(), image.pixels.size(), r, "render");
            if (mirror) mirror_columns(image.pixels.data(), h, w);
            return image_array(std::move(image.pixels), h, w);
          },
          nb::arg("theta") = nb::none(), nb::arg("phi") = nb::none(), nb::arg("size") = nb::none(),
          nb::arg("pixel") = nb::none(), nb::kw_only(), nb::arg("view") = nb::none(), nb::arg("isocenter") = nb::none(),
          nb::arg("rotation") = nb::none(), nb::arg("quaternion") = nb::none(), nb::arg("rotvec") = nb::none(),
          nb::arg("pose") = nb::none(), nb::arg("display") = "detector",
          "The image of view (theta, phi) in degrees, world (LPS) directions: float32 (H, W), line integrals in\n"
          "world units. view: a named patient view instead of theta/phi, 'AP', 'PA', 'LL', 'RL', 'SI' or 'IS'\n"
          "(the CLI's --view; docs/geometry.md). isocenter: (x, y, z) world point the image centre's ray\n"
          "passes through (default: the volume's world centre).\n"
          "Instead of theta/phi: rotation (3, 3), quaternion (w, x, y, z), rotvec (axis * radians) or pose\n"
          "(4, 4) = [[rotation, isocenter], [0, 0, 0, 1]]. A rotation R maps the image's axes to world LPS:\n"
          "R[:, 0] = rows (v), R[:, 1] = columns (u), R[:, 2] = the beam (d); R(theta, phi) = Rz(phi) @ Ry(theta).\n"
          "display: 'detector' (default: seen from the detector, the AP view shows the patient's right on the\n"
          "image's right) or 'source' (columns mirrored: the beam's-eye view, as AP radiographs are shown).\n"
          "size: W or (W, H) pixels; pixel: world units per pixel. Default: W = H = ceil(|volume diagonal| / "
          "pixel),\npixel = the smallest spacing (no view clipped); a pixel alone keeps that field of view.\n"
          "An image whose line integrals are all <= 0 raises DataError (values that are not attenuations).")
      .def(
          "render_many",
          [](PyRenderer& r, const nb::object& views, const nb::object& size, const nb::object& pixel,
             const nb::object& out, const nb::object& iso, const nb::object& rotations, const nb::object& quaternions,
             const nb::object& rotvecs, const nb::object& poses, const nb::object& isocenters,
             const std::string& display) {
            const bool mirror = mirrored(display, "render_many");
            const std::vector<View> list =
                batch_views(PoseArgs{views, rotations, quaternions, rotvecs, poses, isocenters, iso}, "render_many");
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
              for (std::size_t i = done; i < done + take; ++i) {
                require_attenuation_image(dst + i * h * w, h * w, r, "render_many: image " + std::to_string(i));
                if (mirror) mirror_columns(dst + i * h * w, h, w);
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
          nb::arg("views") = nb::none(), nb::arg("size") = nb::none(), nb::arg("pixel") = nb::none(),
          nb::arg("out") = nb::none(), nb::kw_only(), nb::arg("isocenter") = nb::none(),
          nb::arg("rotations") = nb::none(), nb::arg("quaternions") = nb::none(), nb::arg("rotvecs") = nb::none(),
          nb::arg("poses") = nb::none(), nb::arg("isocenters") = nb::none(), nb::arg("display") = "detector",
          "Many views through the library's pipelined batch (FvrRenderer::render_many); returns float32\n"
          "(N, H, W), image i equal bit for bit to render() of view i. The views, one of:\n"
          "  views        (theta, phi) pairs in degrees, or an (N, 2) array (named views: fwvr.named_view(name));\n"
          "  rotations    (N, 3, 3) rotation matrices (R[:, 0] rows, R[:, 1] columns, R[:, 2] beam; world LPS);\n"
          "  quaternions  (N, 4) unit quaternions (w, x, y, z), scalar first;\n"
          "  rotvecs      (N, 3) rotation vectors (axis * angle in radians);\n"
          "  poses        (N, 4, 4) rigid poses [[R, t], [0, 0, 0, 1]]: t is the view's isocentre.\n"
          "isocenter: (x, y, z) world, shared by all views; isocenters: (N, 3), one per view (not with poses).\n"
          "out: an (N, H, W) C-contiguous float32 array filled in place (and returned). display: as render().\n"
          "A bad entry raises UsageError naming its index, e.g. 'render_many: rotations[3]: ...'.")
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
