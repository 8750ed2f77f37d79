#pragma once
// What the convex decomposition (convex_decomposition.cc) and the Bullet world (bullet_world.cc)
// share: hulls, their moments and the shrinking by the collision margin. ComputeHull runs
// Bullet's hull computer, so it is defined in bullet_world.cc, the one file that includes Bullet.

#include <vector>

#include <Eigen/Core>

namespace posebench::sim::internal {

struct Hull {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<int>> faces;  // counter-clockwise seen from outside
};

// With shrink_m > 0 every face moves inwards by shrink_m, clamped to 0.3 of the hull's inner
// radius so that thin pieces keep their volume; *applied_shrink_m receives the amount used.
Hull ComputeHull(const std::vector<Eigen::Vector3d>& points, double shrink_m = 0,
                 double* applied_shrink_m = nullptr);

// Volume, first and second moments of a solid polytope (unit density), by tetrahedra from the
// mean vertex: integral of 1, x and x x^T over the solid.
struct Moments {
  double volume = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
};

Moments HullMoments(const Hull& hull);

struct ShrunkHull {
  std::vector<Eigen::Vector3d> vertices;
  double margin_m = 0;
};

// The hull shrunk by margin_m (less for a thin one) with the margin that restores its size.
// Shrinking splits every vertex of degree > 3, so the result is simplified again to the
// vertex count the hull had.
ShrunkHull ShrinkHull(const std::vector<Eigen::Vector3d>& vertices, double margin_m);

}  // namespace posebench::sim::internal
