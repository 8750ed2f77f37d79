#pragma once
// Surface color for the ray caster: base-color texture lookup and Lambertian shading. Colors
// are multiplied in the textures' own (sRGB) 8-bit space, as simple renderers do.

#include <cmath>
#include <cstdint>

#include <opencv2/core.hpp>

#include "core/texture.h"

namespace posebench::sim {

// The texture lookup is core's (core/texture.h): the recognizer samples model colors with it too.
using ::posebench::FloorSmall;
using ::posebench::MipChain;
using ::posebench::SampleBilinearRepeat;
using ::posebench::SampleTrilinearRepeat;

}  // namespace posebench::sim
