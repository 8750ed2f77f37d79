#pragma once
// The option checks that sim/shapes/ (Support, MakeSupportMesh) and sim/physics/ (decomposition,
// drop and settle options) share, so every such error reads "<field>: <reason>".

#include <cmath>
#include <string>

#include "core/error.h"

namespace posebench::sim::internal {

[[noreturn]] inline void ThrowField(const std::string& field, const std::string& reason) {
  std::string message = field;
  message.append(": ").append(reason);
  throw InputError(message);
}

inline void CheckPositive(const std::string& field, double value) {
  if (!(value > 0) || !std::isfinite(value)) ThrowField(field, "must be a positive number");
}

}  // namespace posebench::sim::internal
