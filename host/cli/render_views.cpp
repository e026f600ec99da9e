#include "cli/render_views.hpp"

#include <chrono>

#include "cli/cli_common.hpp"
#include "cli/progress_line.hpp"
#include "fwvr/io.hpp"

namespace fwvr::cli {

nlohmann::json render_views_pipelined(FvrRenderer& renderer, const std::vector<std::pair<double, double>>& angles,
                                      const ImageGeometry& geometry, const std::vector<std::string>& paths,
                                      RunOutputs& outputs, nlohmann::json& batch,
                                      const std::optional<Vec3>& isocenter) {
  std::vector<View> views;
  views.reserve(angles.size());
  for (const auto& [theta, phi] : angles) {
    views.push_back(View::degrees(theta, phi));
    views.back().isocenter = isocenter;
  }
  nlohmann::json frames = nlohmann::json::array();
  double write_ms = 0;
  const auto t0 = std::chrono::steady_clock::now();
  {
    ProgressLine progress(views.size());
    // Called on the batch's host thread, one view at a time and in order, so the outputs
    // list and the report need no lock; a write that fails stops the batch, and the
    // caller's RunOutputs then removes every file written so far.
    renderer.render_many(views, geometry, [&](std::size_t i, const ImageRef& image, const FrameTimes& times) {
      const auto w0 = std::chrono::steady_clock::now();
      outputs.write(paths[i], [&] { write_npy(paths[i], image); });
      write_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count();
      nlohmann::json f = to_json(times);
      f["theta_deg"] = angles[i].first;
      f["phi_deg"] = angles[i].second;
      f["output"] = paths[i];
      frames.push_back(std::move(f));
      progress.done(i + 1);
    });
  }
  const double wall = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  batch = {{"pipelined", true},
           {"views", views.size()},
           {"wall_ms", wall},
           {"ms_per_view", views.empty() ? 0.0 : wall / double(views.size())},
           {"write_ms", write_ms}};
  return frames;
}

}  // namespace fwvr::cli
