#include "sim/physics/bullet_world.h"

#include <LinearMath/btScalar.h>

namespace posebench::sim {

std::string BulletVersionString() {
  const int version = btGetVersion();  // e.g. 324 for 3.24
  return std::to_string(version / 100) + "." + std::to_string(version % 100);
}

}  // namespace posebench::sim
