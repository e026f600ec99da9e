#pragma once
// A pickled Renderer's plan settings: the planned SpectrumOptions as a tuple of plain Python
// values, rebuilt exactly (a receiver with the same device kind and FFTW planner renders the same
// bits). Options Python cannot set (a spectrum partition) are never part of a Python renderer.
#include "common.hpp"

namespace fwvr::py {

inline constexpr int kRendererStateVersion = 1;

nb::tuple options_state(const SpectrumOptions& options);
SpectrumOptions options_from_state(const nb::handle& state);

}  // namespace fwvr::py
