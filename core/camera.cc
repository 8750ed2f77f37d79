#include "core/camera.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/util.h"

namespace posebench {

void CameraIntrinsics::Check() const {
  auto positive = [](double value, const char* name) {
    if (!std::isfinite(value) || value <= 0)
      throw InputError(std::string(name) + ": must be a positive finite number, got " +
                       std::to_string(value));
  };
  positive(fx, "fx");
  positive(fy, "fy");
  // The size first: a default principal point is derived from it.
  auto size = [](int value, const char* name) {
    if (value < 1 || value > kMaxSizePx)
      throw InputError(std::string(name) + ": must be in 1.." + std::to_string(kMaxSizePx) +
                       ", got " + std::to_string(value));
  };
  size(width_px, "width");
  size(height_px, "height");
  auto principal = [](double value, const char* name) {
    if (!std::isfinite(value) || std::abs(value) > kMaxPrincipalPointPx)
      throw InputError(std::string(name) + ": must be a finite number within +-" +
                       FormatNumber(kMaxPrincipalPointPx) + " px, got " + FormatNumber(value));
  };
  principal(cx, "cx");
  principal(cy, "cy");
  // Every pixel's ray must be a finite direction the ray caster accepts: a focal length that is
  // positive but tiny (1e-320) passes the test above, yet gives infinite ray slopes.
  auto slope = [](double focal_px, double center_px, int size_px, const char* name) {
    const double edge_px =
        std::max(std::abs(-0.5 - center_px), std::abs(size_px - 0.5 - center_px));
    if (!(edge_px / focal_px <= kMaxRaySlope))
      throw InputError(std::string(name) + ": the image edge lies " +
                       FormatNumber(edge_px / focal_px) +
                       " focal lengths off the optical axis (a field of view near 180 deg); at "
                       "most " +
                       FormatNumber(kMaxRaySlope) + ", got " + FormatNumber(focal_px));
  };
  slope(fx, cx, width_px, "fx");
  slope(fy, cy, height_px, "fy");
}

}  // namespace posebench
