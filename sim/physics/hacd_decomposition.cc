// Bullet's HACD (libHACD of bullet-extras) behind internal::HacdClusterHulls; the one file that
// includes its headers.
#include <cstddef>
#include <vector>

#include <HACD/hacdHACD.h>

#include "core/error.h"
#include "sim/physics/convex_decomposition_internal.h"

namespace posebench::sim::internal {

std::vector<std::vector<Eigen::Vector3d>> HacdClusterHulls(
    const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& triangles,
    const ConvexDecompositionOptions& options) {
  // HACD normalizes the points in place (and back), so it gets copies.
  std::vector<HACD::Vec3<HACD::Real>> points;
  points.reserve(vertices.size());
  for (const auto& v : vertices) points.emplace_back(v.x(), v.y(), v.z());
  std::vector<HACD::Vec3<long>> faces;
  faces.reserve(triangles.size());
  for (const auto& t : triangles) faces.emplace_back(t[0], t[1], t[2]);
  HACD::HACD hacd;
  hacd.SetPoints(points.data());
  hacd.SetNPoints(points.size());
  hacd.SetTriangles(faces.data());
  hacd.SetNTriangles(faces.size());
  hacd.SetCompacityWeight(0.1);
  hacd.SetVolumeWeight(0.0);
  hacd.SetNClusters(static_cast<std::size_t>(options.hacd_min_clusters));
  hacd.SetNVerticesPerCH(static_cast<std::size_t>(options.max_hull_vertices));
  // HACD's unit: the bounding box diagonal is 2 * scale (scale 1000 by default).
  hacd.SetConcavity(options.hacd_concavity_fraction * 2 * hacd.GetScaleFactor());
  hacd.SetAddExtraDistPoints(false);  // a ray cast per triangle pair: quadratic
  hacd.SetAddNeighboursDistPoints(false);
  hacd.SetAddFacesPoints(false);
  POSEBENCH_CHECK(hacd.Compute()) << "HACD failed";
  std::vector<std::vector<Eigen::Vector3d>> hulls;
  for (std::size_t c = 0; c < hacd.GetNClusters(); ++c) {
    std::vector<HACD::Vec3<HACD::Real>> hull_points(hacd.GetNPointsCH(c));
    std::vector<HACD::Vec3<long>> hull_triangles(hacd.GetNTrianglesCH(c));
    if (hull_points.empty()) continue;
    hacd.GetCH(c, hull_points.data(), hull_triangles.data());
    std::vector<Eigen::Vector3d> hull;
    hull.reserve(hull_points.size());
    for (const auto& p : hull_points) hull.emplace_back(p.X(), p.Y(), p.Z());
    hulls.push_back(std::move(hull));
  }
  return hulls;
}

}  // namespace posebench::sim::internal
