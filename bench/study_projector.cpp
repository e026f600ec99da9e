// projector: the cost of Pᵀ against P (fwvr::Projector) on the CThead, one plan, the same views.
//   forward per view   render_many of the views on the current spectrum (P without the rebuild)
//   adjoint per view   the views' 2-D transposed FFTs and spread kernels (Pᵀ without the one
//                      fold + 3-D FFT + weights at the end, reported apart as volume_ms)
//   set_volume_ms      the spectrum rebuilt from a new volume (P's per-volume cost)
//   pose per view      pose_vjp of the views (the cotangents' 2-D FFTs and the pose sums)
// Rounds alternate forward and adjoint (in_turn), so load drift hits both alike; medians.
#include "fwvr/projector.hpp"
#include "harness.hpp"

namespace fwvr::bench {

json study_projector(Context& ctx) {
  json r = {{"study", "projector"}};
  if (ctx.lacks_cthead(r)) return r;
  const Volume& vol = *ctx.cthead();
  const ImageGeometry base = default_image_geometry(vol.dims, vol.spacing);
  const int side = ctx.quick() ? 256 : 512;
  const ImageGeometry g{side, side, base.pixel * double(base.width) / side};
  const int n = ctx.views(32, 8);
  json sets = json::array();
  for (const char* kind : {"oblique", "orbit"}) {
    std::vector<View> views;
    if (std::string(kind) == "oblique")
      views = spiral_views(n);
    else
      for (int i = 0; i < n; ++i) views.push_back(View::degrees(90, 180.0 * i / n));
    Projector p(ctx.device, vol, views, g);
    std::vector<float> images(p.image_values()), back(p.volume_values());
    p.set_volume(vol.voxels.data());
    p.project(views, images.data());  // warm-up: programs, FFT plans
    p.backproject_many(views, images.data(), back.data());
    std::vector<double> fwd, adj, spread, image, volume_ms, set_ms, pose;
    std::vector<double> gradients(6 * views.size());
    const int rounds = ctx.quick() ? 2 : 5;
    for (int k = 0; k < rounds; ++k) {
      in_turn(
          std::size_t(k),
          [&] {
            p.project(views, images.data());
            fwd.push_back(p.last_times().render_ms / double(n));
          },
          [&] {
            p.backproject_many(views, images.data(), back.data());
            const ProjectorTimes& t = p.last_times();
            adj.push_back((t.total_ms - t.volume_ms) / double(n));
            spread.push_back(t.spread_ms / double(n));
            image.push_back(t.image_ms / double(n));
            volume_ms.push_back(t.volume_ms);
          });
      p.set_volume(vol.voxels.data());
      set_ms.push_back(p.last_times().spectrum_ms);
      p.pose_vjp(views, images.data(), gradients.data());
      pose.push_back(p.last_times().pose_ms / double(n));
    }
    const double ratio = stats_of(adj).median / stats_of(fwd).median;
    sets.push_back({{"views", kind},
                    {"count", n},
                    {"kernel", spectrum_kernel_name(p.kernel())},
                    {"forward_per_view_ms", stats_json(fwd)},
                    {"adjoint_per_view_ms", stats_json(adj)},
                    {"adjoint_spread_per_view_ms", stats_json(spread)},
                    {"adjoint_image_fft_per_view_ms", stats_json(image)},
                    {"adjoint_volume_ms", stats_json(volume_ms)},
                    {"set_volume_ms", stats_json(set_ms)},
                    {"pose_vjp_per_view_ms", stats_json(pose)},
                    {"adjoint_over_forward", ratio},
                    {"pose_over_forward", stats_of(pose).median / stats_of(fwd).median}});
    std::cerr << "projector " << kind << ": forward " << stats_of(fwd).median << " ms/view, adjoint "
              << stats_of(adj).median << " ms/view (spread " << stats_of(spread).median << "), ratio " << ratio
              << ", volume stage " << stats_of(volume_ms).median << " ms, set_volume " << stats_of(set_ms).median
              << " ms, pose_vjp " << stats_of(pose).median << " ms/view\n";
  }
  r["image"] = g;
  r["sets"] = sets;
  return r;
}

}  // namespace fwvr::bench
