#include "core/camera.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace posebench {

void CameraIntrinsics::Check() const {
  auto positive = [](double value, const char* name) {
    if (!std::isfinite(value) || value <= 0)
      throw InputError(std::string(name) + ": must be a positive finite number, got " +
                       std::to_string(value));
  };
  positive(fx, "fx");
  positive(fy, "fy");
  if (!std::isfinite(cx)) throw InputError("cx: must be finite");
  if (!std::isfinite(cy)) throw InputError("cy: must be finite");
  auto size = [](int value, const char* name) {
    if (value < 1 || value > kMaxSizePx)
      throw InputError(std::string(name) + ": must be in 1.." + std::to_string(kMaxSizePx) +
                       ", got " + std::to_string(value));
  };
  size(width_px, "width");
  size(height_px, "height");
}

}  // namespace posebench
