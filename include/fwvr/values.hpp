#pragma once
// CT value mapping applied before the transform.
// Default (ValueMap::automatic): data whose minimum is below -500 is taken as Hounsfield
// units and mapped to attenuation μ = max(0, (HU+1000)/1000); anything else is used as is.
#include <string>

#include "fwvr/export.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

enum class ValueMap { automatic, none, hu_to_mu, window };

struct FWVR_API ValueMapping {
  ValueMap map = ValueMap::automatic;
  double window_lo = 0.0;  // ValueMap::window: clamp to [lo, hi], then rescale to [0, 1]
  double window_hi = 1.0;
};

FWVR_API ValueMapping parse_value_mapping(const std::string& text);  // "auto", "none", "hu", "window:LO,HI"
// Returns the mapping actually applied (automatic resolved to none or hu_to_mu).
FWVR_API ValueMap apply_value_mapping(Volume& volume, const ValueMapping& mapping);
// What ValueMap::automatic resolves to for data whose least value is `volume_min` (a volume
// read in slabs decides on the minimum over every slab).
FWVR_API ValueMap automatic_value_map(double volume_min);

}  // namespace fwvr
