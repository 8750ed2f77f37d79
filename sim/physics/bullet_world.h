#pragma once
// Bullet rigid-body physics, behind this header so that no Bullet header leaks out of sim/.

#include <string>

namespace posebench::sim {

// The Bullet version this build links, e.g. "3.24".
std::string BulletVersionString();

}  // namespace posebench::sim
