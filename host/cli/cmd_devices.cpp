#include <iostream>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"

namespace fwvr::cli {

void add_devices_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand("devices", "list OpenCL platforms and devices");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "print a JSON array");
  cmd->callback([&run, json] {
    run = [json] {
      auto devices = list_devices();
      if (*json) {
        nlohmann::json out = nlohmann::json::array();
        for (auto& d : devices) out.push_back(to_json(d));
        std::cout << out.dump(2) << "\n";
        return 0;
      }
      if (devices.empty()) std::cout << "no OpenCL devices found\n";
      for (auto& d : devices)
        std::cout << d.index << ": " << d.platform << " / " << d.name << " [" << d.type << ", " << d.version << ", "
                  << (d.global_memory >> 20) << " MiB, max alloc " << (d.max_allocation >> 20) << " MiB, "
                  << d.compute_units << " compute units]\n";
      return 0;
    };
  });
}

}  // namespace fwvr::cli
