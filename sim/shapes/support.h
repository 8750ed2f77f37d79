#pragma once
// The static support that settled objects rest on: a table, a bin, or a bin standing on the
// table, made of boxes. The physics (sim/physics/bullet_world.h) collides with exactly these
// boxes and the renderer draws them as MakeSupportMesh's textured mesh.
//
// Frames: world z is up; the table top is the plane z = 0.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/mesh.h"
#include "core/pose.h"

namespace posebench::sim {

struct Support {
  enum class Kind { kTable, kBin, kTableAndBin };
  Kind kind = Kind::kTable;
  // Table top extents along x and y, meters, centered at the world origin, top at z = 0.
  Eigen::Vector2d table_size_m{1.2, 0.8};
  // Inner extents of the bin along x and y and the wall height above its floor, meters.
  Eigen::Vector3d bin_inner_size_m{0.4, 0.3, 0.15};
  // Thickness of the bin's walls and floor, meters.
  double wall_thickness_m = 0.01;
  // Bin frame: origin at the center of the inner floor (the surface objects rest on), z up.
  // With kTableAndBin put it at z = wall_thickness_m to stand the bin on the table.
  Pose world_from_bin;
  // Throws InputError naming the field.
  void Check() const;
};

// Height of the surface objects rest on: 0 for the table, the bin's inner floor otherwise.
double SupportSurfaceHeightM(const Support& support);

// The static support as a textured mesh in the world frame (identity pose): exactly the boxes
// that collide, with UVs in meters / uv_period_m and a procedural wood-like texture of
// texture_size_px squared.
Mesh MakeSupportMesh(const Support& support, int texture_size_px = 256, double uv_period_m = 0.25);

// One box of the support.
struct SupportBox {
  Pose world_from_box;             // box center
  Eigen::Vector3d half_extents_m;  // along the box axes
};

// The boxes of the support in the world frame: the table (top at z = 0) unless it is a lone bin,
// and the bin's floor and four walls unless it is the table alone.
std::vector<SupportBox> SupportBoxes(const Support& support);

}  // namespace posebench::sim
