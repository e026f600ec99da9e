#pragma once
// The library's messages name its C++ options (SpectrumOptions::tolerance, View::theta); raised
// in Python they name the Python parameters instead (tol, theta), as the CLI's name its flags.
#include <string>

namespace fwvr::py {

std::string in_python_terms(std::string message);

}  // namespace fwvr::py
