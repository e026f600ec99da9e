#pragma once
// Measured FFTW plans, remembered across processes. FFTW_MEASURE picks a faster algorithm
// than FFTW_ESTIMATE, and planning from wisdom also skips ESTIMATE's own search (tens of ms
// per 2-D size), but measuring costs seconds: the wisdom of each problem (kind, shape,
// threads) is kept in $XDG_CACHE_HOME/fwvr (default ~/.cache/fwvr), one file per problem,
// written atomically, as PoCL keeps compiled kernels. A missing, corrupt or unwritable cache
// never fails a plan: it falls back to measuring, and that to estimating.
// FWVR_FFTW_PLANNER=estimate plans with FFTW_ESTIMATE only (the same bits on every run, as
// the golden-image tests need); =measure is the default.
#include <fftw3.h>

#include <functional>
#include <string>

#include "pipeline/fftw_util.hpp"

namespace fwvr::detail {

enum class FftwPlanner { estimate, measure };
FftwPlanner fftw_planner();                  // from FWVR_FFTW_PLANNER (read once)
void set_fftw_planner(FftwPlanner planner);  // tests: overrides the environment

// The cache directory ("" when neither XDG_CACHE_HOME nor HOME is set).
std::string fftw_wisdom_dir();

// Plans through `make(flags)`, which must plan on scratch arrays (FFTW_MEASURE overwrites
// them). `key` names the problem (kind, sizes, threads, in/out of place); the FFTW version
// is added to it. Caller holds fftw_planner_mutex(). `ms` (optional) gets the planning time.
fftwf_plan plan_with_wisdom(const std::string& key, unsigned extra_flags,
                            const std::function<fftwf_plan(unsigned flags)>& make, double* ms = nullptr);

}  // namespace fwvr::detail
