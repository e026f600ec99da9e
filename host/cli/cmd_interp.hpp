#pragma once
// View interpolation (Algorithm 3) on the command line: shared options and the
// `render --method interp` path (host/cli/cmd_interp.cpp).
#include <string>
#include <utility>
#include <vector>

#include "cli/cli_common.hpp"
#include "cli/run_outputs.hpp"
#include "fwvr/interp.hpp"

namespace fwvr::cli {

struct InterpSettings {
  std::string stack;              // --stack FILE (.fwvs); empty: build from --dtheta/--dphi
  double dtheta = 10, dphi = 10;  // degrees
  int pole_refine = 2;            // --pole-refine K (1: the paper's regular grid)
  bool hemisphere = false;        // --hemisphere: the paper's θ ≤ 90° stack, mirrored beyond
  std::string scheme = "bilinear";
  void add(CLI::App& app);  // --stack, --dtheta, --dphi, --view-interp
};

// The stack of --stack (its geometry: --size/--pixel must match it) or one built from
// --dtheta/--dphi for settings.geometry(); `geometry` becomes the stack's. Progress on stderr.
ViewStack load_or_build_stack(const InterpSettings& interp, const RenderSettings& settings, FwvrRenderer& renderer,
                              const Volume& volume, ImageGeometry& geometry);

// Renders `views` with a loaded or freshly built stack, writing outputs[i] for view i and
// (when non-empty) the report to timings_path.
int run_interp_render(const RenderSettings& settings, const InterpSettings& interp, const LoadedVolume& loaded,
                      Device& device, const std::vector<std::pair<double, double>>& views,
                      const std::vector<std::string>& outputs, bool json, const std::string& timings_path,
                      RunOutputs& run_outputs);

}  // namespace fwvr::cli
