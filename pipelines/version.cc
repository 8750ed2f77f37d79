#include "pipelines/version.h"

#include <assimp/version.h>
#include <opencv2/core/version.hpp>

#include "sim/physics/bullet_world.h"

namespace posebench::pipelines {

std::string VersionText() {
  // Embree and PCL versions come from their CMake packages at configure time (no header of
  // theirs is needed here); OpenCV, assimp and Bullet report their own.
  const std::string assimp = std::to_string(aiGetVersionMajor()) + "." +
                             std::to_string(aiGetVersionMinor()) + "." +
                             std::to_string(aiGetVersionPatch());
  return std::string("posebench ") + POSEBENCH_VERSION + "\n" + "  Embree " +
         POSEBENCH_EMBREE_VERSION + "\n" + "  Bullet " + sim::BulletVersionString() + "\n" +
         "  OpenCV " + CV_VERSION + "\n" + "  PCL " + POSEBENCH_PCL_VERSION + "\n" + "  assimp " +
         assimp + "\n";
}

}  // namespace posebench::pipelines
