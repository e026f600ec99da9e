#pragma once
// Each subcommand registers its options on the root app and sets `run` when chosen.
#include <CLI/CLI.hpp>

#include <functional>

namespace fwvr::cli {

using Action = std::function<int()>;
void add_devices_command(CLI::App& root, Action& run);
void add_info_command(CLI::App& root, Action& run);
void add_render_command(CLI::App& root, Action& run);
void add_demo_command(CLI::App& root, Action& run);
void add_progressive_command(CLI::App& root, Action& run);
void add_precompute_command(CLI::App& root, Action& run);  // cmd_interp.cpp
void add_orbit_command(CLI::App& root, Action& run);       // cmd_interp.cpp
// Client–server progressive rendering.
void add_serve_command(CLI::App& root, Action& run);   // cmd_serve.cpp
void add_client_command(CLI::App& root, Action& run);  // cmd_client.cpp
void add_view_command(CLI::App& root, Action& run);    // cmd_view.cpp: the browser viewer

}  // namespace fwvr::cli
