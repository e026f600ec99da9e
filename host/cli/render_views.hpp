#pragma once
#include <optional>
// render --views with --method fvr: the views through FvrRenderer::render_many, each one
// written atomically (npy) by the batch's sink as soon as it is done.
#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

#include "cli/run_outputs.hpp"
#include "fwvr/render.hpp"

namespace fwvr::cli {

// `angles` (θ, φ in degrees) to `paths`, in order; returns the per-view report entries
// (stage times, angles, output) and fills `batch` with the whole batch's wall time.
nlohmann::json render_views_pipelined(FvrRenderer& renderer, const std::vector<std::pair<double, double>>& angles,
                                      const ImageGeometry& geometry, const std::vector<std::string>& paths,
                                      RunOutputs& outputs, nlohmann::json& batch,
                                      const std::optional<Vec3>& isocenter = std::nullopt);

}  // namespace fwvr::cli
