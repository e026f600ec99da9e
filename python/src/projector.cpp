// fwvr._Projector: the library's Projector (P and its exact transpose Pᵀ) over caller memory;
// python/fwvr/projector.py wraps it as fwvr.Projector (shapes, frameworks, messages).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <algorithm>

#include "common.hpp"
#include "fwvr/error.hpp"
#include "fwvr/projector.hpp"
#include "poses.hpp"

namespace fwvr::py {
namespace {

using Volume3 = nb::ndarray<const float, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Out3 = nb::ndarray<float, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

struct PyProjector {
  nb::object angles;  // the (N, 2) views given, float64
  std::shared_ptr<Device> device;
  std::unique_ptr<Projector> projector;
  nb::dict plan;
  ObjectLock mutex;
};

// views: (N, 2) (theta, phi) in degrees, as render_many's, N >= 1; the float64 array itself is kept
// (pose_views passes it on when other poses give isocentres only).
nb::object projector_angles(const nb::handle& views) {
  nb::module_ np = nb::module_::import_("numpy");
  nb::object a = np.attr("ascontiguousarray")(views, "dtype"_a = np.attr("float64"));
  const nb::tuple shape = nb::cast<nb::tuple>(a.attr("shape"));
  if (nb::cast<long>(a.attr("ndim")) != 2 || nb::cast<long>(shape[1]) != 2 || nb::cast<long>(shape[0]) < 1)
    fail(ErrorKind::Usage, "Projector: views must be (theta, phi) pairs in degrees, shape (N, 2) with N >= 1");
  return a;
}

// Other poses, through render_many's parser (poses.hpp): rotations (N, 3, 3), columns (v, u, d),
// and/or isocentres (N, 3); neither: the projector's own views.
std::vector<View> pose_views(PyProjector& p, const nb::object& rotations, const nb::object& isocenters) {
  if (rotations.is_none() && isocenters.is_none()) return p.projector->views();
  const nb::object none = nb::none();
  return batch_views(PoseArgs{rotations.is_none() ? p.angles : none, rotations, none, none, none, isocenters, none},
                     "Projector");
}

void check_shape(const char* what, std::size_t a, std::size_t b, std::size_t c, std::size_t ea, std::size_t eb,
                 std::size_t ec) {
  if (a != ea || b != eb || c != ec)
    fail(ErrorKind::Usage, std::string(what) + " has shape (" + std::to_string(a) + ", " + std::to_string(b) + ", " +
                               std::to_string(c) + "), the projector needs (" + std::to_string(ea) + ", " +
                               std::to_string(eb) + ", " + std::to_string(ec) + ")");
}

}  // namespace

void bind_projector(nb::module_& m) {
  nb::class_<PyProjector>(m, "_Projector", "The library's Projector; use fwvr.Projector.")
      .def(
          "__init__",
          [](PyProjector* self, const PyVolume& grid, const nb::handle& views, const nb::object& size,
             const nb::object& pixel, std::optional<double> tol, std::optional<std::string> kernel,
             std::optional<double> pad, const PyDevice* device, bool mask) {
            auto dev = device_or_default(device);
            nb::object angles = projector_angles(views);
            std::vector<View> list = angle_views(angles, "Projector: views");
            nb::dict plan;
            SpectrumOptions options =
                planned_options(grid.volume, PlanArgs{tol, kernel, pad, double(list.size())}, dev->info(), plan);
            options.mask_shadow = mask;
            const ImageGeometry g =
                image_geometry(default_image_geometry(grid.volume.dims, grid.volume.spacing), size, pixel);
            std::unique_ptr<Projector> p;
            {
              nb::gil_scoped_release release;
              p = std::make_unique<Projector>(*dev, grid.volume, std::move(list), g, options);
            }
            plan["interp"] = spectrum_kernel_name(p->kernel());
            const SpectrumGeometry& sg = p->spectrum();
            plan["spectrum_padded"] = nb::make_tuple(sg.padded[0], sg.padded[1], sg.padded[2]);
            plan["spectrum_bytes"] = sg.device_bytes();
            new (self) PyProjector;
            self->angles = std::move(angles);
            self->device = std::move(dev);
            self->projector = std::move(p);
            self->plan = plan;
          },
          nb::arg("grid"), nb::arg("views"), nb::kw_only(), nb::arg("size") = nb::none(), nb::arg("pixel") = nb::none(),
          nb::arg("tol") = nb::none(), nb::arg("kernel") = nb::none(), nb::arg("pad") = nb::none(),
          nb::arg("device").none() = nb::none(), nb::arg("mask") = true)
      .def(
          "forward",
          [](PyProjector& p, const Volume3& x, Out3& out) {
            const auto& d = p.projector->spectrum().dims;
            check_shape("Projector.forward: x", x.shape(0), x.shape(1), x.shape(2), d[2], d[1], d[0]);
            const ImageGeometry& ig = p.projector->image();
            check_shape("Projector.forward: out", out.shape(0), out.shape(1), out.shape(2), p.projector->views().size(),
                        std::size_t(ig.height), std::size_t(ig.width));
            nb::gil_scoped_release release;
            ObjectLock::Hold lock(p.mutex, "Projector");
            p.projector->forward(x.data(), out.data());
          },
          nb::arg("x"), nb::arg("out"))
      .def(
          "adjoint",
          [](PyProjector& p, const Volume3& y, Out3& out) {
            const ImageGeometry& ig = p.projector->image();
            check_shape("Projector.adjoint: y", y.shape(0), y.shape(1), y.shape(2), p.projector->views().size(),
                        std::size_t(ig.height), std::size_t(ig.width));
            const auto& d = p.projector->spectrum().dims;
            check_shape("Projector.adjoint: out", out.shape(0), out.shape(1), out.shape(2), d[2], d[1], d[0]);
            nb::gil_scoped_release release;
            ObjectLock::Hold lock(p.mutex, "Projector");
            p.projector->adjoint(y.data(), out.data());
          },
          nb::arg("y"), nb::arg("out"))
      .def(
          "set_volume",
          [](PyProjector& p, const Volume3& x) {
            const auto& d = p.projector->spectrum().dims;
            check_shape("Projector.set_volume: x", x.shape(0), x.shape(1), x.shape(2), d[2], d[1], d[0]);
            nb::gil_scoped_release release;
            ObjectLock::Hold lock(p.mutex, "Projector");
            p.projector->set_volume(x.data());
          },
          nb::arg("x"))
      .def(
          "project",
          [](PyProjector& p, const nb::object& rotations, const nb::object& isocenters) {
            const std::vector<View> views = pose_views(p, rotations, isocenters);
            const ImageGeometry& ig = p.projector->image();
            const std::size_t n = views.size(), h = std::size_t(ig.height), w = std::size_t(ig.width);
            std::vector<float> images(n * h * w);
            {
              nb::gil_scoped_release release;
              ObjectLock::Hold lock(p.mutex, "Projector");
              p.projector->project(views, images.data());
            }
            nb::module_ np = nb::module_::import_("numpy");
            nb::object out = np.attr("empty")(nb::make_tuple(n, h, w), "dtype"_a = np.attr("float32"));
            auto o = nb::cast<Out3>(out);
            std::copy(images.begin(), images.end(), o.data());
            return out;
          },
          nb::arg("rotations").none(), nb::arg("isocenters").none())
      .def(
          "backproject",
          [](PyProjector& p, const Volume3& y, const nb::object& rotations, const nb::object& isocenters, Out3& out) {
            const std::vector<View> views = pose_views(p, rotations, isocenters);
            const ImageGeometry& ig = p.projector->image();
            check_shape("Projector.backproject: y", y.shape(0), y.shape(1), y.shape(2), views.size(),
                        std::size_t(ig.height), std::size_t(ig.width));
            const auto& d = p.projector->spectrum().dims;
            check_shape("Projector.backproject: out", out.shape(0), out.shape(1), out.shape(2), d[2], d[1], d[0]);
            nb::gil_scoped_release release;
            ObjectLock::Hold lock(p.mutex, "Projector");
            p.projector->backproject_many(views, y.data(), out.data());
          },
          nb::arg("y"), nb::arg("rotations").none(), nb::arg("isocenters").none(), nb::arg("out"))
      .def(
          "pose_vjp",
          [](PyProjector& p, const Volume3& y, const nb::object& rotations, const nb::object& isocenters) {
            const std::vector<View> views = pose_views(p, rotations, isocenters);
            const ImageGeometry& ig = p.projector->image();
            check_shape("Projector.pose_vjp: y", y.shape(0), y.shape(1), y.shape(2), views.size(),
                        std::size_t(ig.height), std::size_t(ig.width));
            std::vector<double> g(views.size() * 6);
            {
              nb::gil_scoped_release release;
              ObjectLock::Hold lock(p.mutex, "Projector");
              p.projector->pose_vjp(views, y.data(), g.data());
            }
            nb::module_ np = nb::module_::import_("numpy");
            nb::object out = np.attr("array")(nb::cast(g), "dtype"_a = np.attr("float64"));
            return out.attr("reshape")(nb::make_tuple(views.size(), 6));
          },
          nb::arg("y"), nb::arg("rotations").none(), nb::arg("isocenters").none())
      .def_prop_ro("shape",
                   [](PyProjector& p) {
                     const auto& d = p.projector->spectrum().dims;
                     return nb::make_tuple(d[2], d[1], d[0]);
                   })
      .def_prop_ro("image_shape",
                   [](PyProjector& p) {
                     const ImageGeometry& ig = p.projector->image();
                     return nb::make_tuple(p.projector->views().size(), ig.height, ig.width);
                   })
      .def_prop_ro("pixel", [](PyProjector& p) { return p.projector->image().pixel; })
      .def_prop_ro("plan", [](PyProjector& p) { return p.plan.attr("copy")(); })
      .def_prop_ro("timings", [](PyProjector& p) {
        const ProjectorTimes& t = p.projector->last_times();
        nb::dict d;
        d["spectrum_ms"] = t.spectrum_ms;
        d["render_ms"] = t.render_ms;
        d["image_ms"] = t.image_ms;
        d["spread_ms"] = t.spread_ms;
        d["volume_ms"] = t.volume_ms;
        d["pose_ms"] = t.pose_ms;
        d["total_ms"] = t.total_ms;
        return d;
      });
}

}  // namespace fwvr::py
