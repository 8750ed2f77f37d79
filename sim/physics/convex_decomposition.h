#pragma once
// Convex decomposition of a mesh into the hulls the physics collides with (sim/physics/
// bullet_world.h builds its bodies from them).
//
// Each object is a compound of convex hulls. ComputeCollisionModel splits a mesh by axis-aligned
// planes (greedy, largest hull-vs-solid volume excess first) until every piece is nearly convex,
// so a convex object keeps one hull and a mug keeps its cavity open. Hulls are shrunk by the
// collision margin (ConvexDecompositionOptions::collision_margin_m).
//
// Frame: the object frame of the mesh as given, meters.

#include <vector>

#include <Eigen/Core>

#include "core/mesh.h"

namespace posebench::sim {

struct ConvexDecompositionOptions {
  // An object whose hull exceeds its solid by less than this fraction is treated as convex
  // (one hull): a can's recessed lid, a jar's neck.
  double convex_excess_fraction = 0.06;
  // Otherwise a piece is final when its hull exceeds the solid inside it by less than this
  // fraction of the whole object's solid volume.
  double max_excess_fraction = 0.004;
  // At most this many hulls per object (the pieces with the largest excess are split first).
  int max_hulls = 32;
  // Candidate cut planes per axis and piece.
  int planes_per_axis = 7;
  // Pieces thinner than this along an axis are not cut along it, meters.
  double min_piece_extent_m = 0.004;
  // Hulls are simplified to at most max_hull_vertices vertices, dropping only vertices that lie
  // within simplify_tolerance_m outside the simplified hull (speed: Bullet scans every vertex).
  double simplify_tolerance_m = 0.0003;
  int max_hull_vertices = 160;
  // Columns of the solid-volume sampling grid along the longer side of the bounding box.
  int volume_grid_columns = 128;
  // Bullet rounds every hull by a collision margin, and its contacts with polyhedral features
  // lie between the hulls without it, so hulls are shrunk by the margin (a thin piece by at most
  // 0.3 of its inner radius) for GJK and resting objects sink up to one margin into the support
  // and two into each other. Hence small: with 2 mm objects sank 2-2.5 mm into the table, with
  // 0.5 mm they stay within the 1 mm the physics tests allow.
  double collision_margin_m = 0.0005;
  // Throws InputError naming the field.
  void Check() const;
};

// Convex pieces of an object, in its object frame, meters (not shrunk by any margin).
struct CollisionModel {
  std::vector<std::vector<Eigen::Vector3d>> hull_vertices_m;  // one vertex list per hull
  // What Bullet gets: each hull shrunk by its margin (per hull, as hull_vertices_m). Empty in a
  // model built by hand; the physics then shrinks hull_vertices_m itself by the default margin.
  std::vector<std::vector<Eigen::Vector3d>> shrunk_hull_vertices_m;
  std::vector<double> hull_margins_m;
  double hull_volume_m3 = 0;   // sum over the hulls
  double solid_volume_m3 = 0;  // of the closed mesh (sampled), for comparison
};

// Throws InputError when the mesh has no triangles.
CollisionModel ComputeCollisionModel(
    const Mesh& mesh, const ConvexDecompositionOptions& options = ConvexDecompositionOptions());

// Whether x_in_object lies inside any hull of the model (a hollow mug's inside does not).
bool CollisionModelContains(const CollisionModel& model, const Eigen::Vector3d& x_in_object);

}  // namespace posebench::sim
