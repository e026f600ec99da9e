#pragma once
// The library names its parameters in API terms (SpectrumOptions::pad, ImageGeometry::size);
// a CLI user set them through flags, so the CLI's error line names the flag instead.
#include <string>

namespace fwvr::cli {

// `message` with every API parameter name the CLI sets through a flag replaced by that flag.
std::string in_cli_terms(std::string message);

}  // namespace fwvr::cli
