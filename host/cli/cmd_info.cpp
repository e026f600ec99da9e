#include <algorithm>
#include <iostream>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "render/spectrum.hpp"

namespace fwvr::cli {

void add_info_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand("info", "dims, type, spacing, value range and memory plan of a volume");
  auto vol = std::make_shared<VolumeOptions>();
  auto settings = std::make_shared<RenderSettings>();
  auto json = std::make_shared<bool>(false);
  vol->add(*cmd);
  cmd->add_option("--interp", settings->interp, "kernel the plan is for")->capture_default_str();
  cmd->add_option("--pad", settings->pad, "zero-padding fraction")->capture_default_str();
  cmd->add_flag("--json", *json, "print one JSON object");
  cmd->callback([&run, vol, settings, json] {
    run = [vol, settings, json] {
      auto loaded = load_volume(*vol);
      const Volume& v = loaded.volume;
      auto [lo, hi] = std::minmax_element(v.voxels.begin(), v.voxels.end());
      auto geometry = detail::plan_spectrum(v, settings->spectrum());
      std::size_t volume_bytes = v.count() * sizeof(float);
      std::size_t fft_bytes = 2 * (geometry.padded[0] / 2 + 1) * geometry.padded[1] * geometry.padded[2] * sizeof(float);
      nlohmann::json out = {
          {"source", v.source}, {"dims", v.dims}, {"type", v.stored_type}, {"spacing", v.spacing},
          {"value_map", loaded.value_map}, {"min", *lo}, {"max", *hi},
          {"memory_plan", {{"volume_host_bytes", volume_bytes}, {"fft3d_host_bytes", fft_bytes},
                           {"spectrum_device_bytes", geometry.device_bytes()}}},
          {"spectrum", to_json(geometry)}};
      if (*json) {
        std::cout << out.dump(2) << "\n";
        return 0;
      }
      std::cout << "source      " << v.source << "\n"
                << "dims        " << v.dims[0] << " x " << v.dims[1] << " x " << v.dims[2] << " (" << v.stored_type << ")\n"
                << "spacing     " << v.spacing[0] << ", " << v.spacing[1] << ", " << v.spacing[2] << "\n"
                << "values      " << *lo << " .. " << *hi << " (after value map '" << loaded.value_map << "')\n"
                << "padded FFT  " << geometry.padded[0] << " x " << geometry.padded[1] << " x " << geometry.padded[2]
                << " (pad " << settings->pad << ", " << settings->interp << ")\n"
                << "memory      volume " << (volume_bytes >> 20) << " MiB host, 3-D FFT " << (fft_bytes >> 20)
                << " MiB host (transient), spectrum " << (geometry.device_bytes() >> 20) << " MiB device\n";
      return 0;
    };
  });
}

}  // namespace fwvr::cli
