#pragma once
// The stable resting poses of an object on a flat table, found by dropping it (issue 20): the
// turntable records an object in each of them so that a recognizer is trained on every way the
// object can lie, not only upright.
//
// Method (sim/physics/README.md has the derivation and the measured figures): the object, as
// the scenes collide it (its CollisionModel, bullet_world.h's settling), is dropped onto a large
// table from `drops` orientations drawn uniformly on SO(3), one drop per Bullet world, and
// simulated until it is at rest. A rest is described by the table's up direction in the object
// frame (the yaw about the vertical does not change how the object lies); drops whose up
// directions are chained within cluster_angle_deg of each other are one resting pose (single
// linkage). Two such poses are then one when the object rolls from one to the other without
// lifting its center of mass (neutral equilibrium: a can lying on its side, whose up direction
// can be anywhere on a circle, is one pose even where the drops left gaps in that circle; a box's
// faces, a mug's handle left or right, are not). Poses held by at least min_share of the settled
// drops are kept.
//
// Frames: table = z up, the table top is the plane z = 0 (bullet_world.h's world). Every pose is
// table_from_object (x_in_table = R x_in_object + t) in the object frame of the mesh as given.
//
// Determinism: drop i draws only from DeriveSeed(seed, i), each drop has its own world, and the
// clustering runs over the drops in index order, so the result is the same on any thread count.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/mesh.h"
#include "core/pose.h"
#include "sim/physics/bullet_world.h"
#include "sim/physics/convex_decomposition.h"

namespace posebench::sim {

struct RestingPoseOptions {
  // Orientations dropped (uniform on SO(3)), >= 1. The share of a pose is known to about
  // sqrt(share / drops): 200 drops tell a 3 % pose (6 drops) from a can's rests tilted
  // on its chamfer (1-3 %).
  int drops = 200;
  // Height of the object's lowest point above the table at release, meters (low, so the object
  // lands where it was put down and bounces little, as a hand places it).
  double drop_height_m = 0.01;
  // Two rests are the same pose when their up directions in the object frame are within this
  // angle, degrees in (0, 90); chains of such pairs are one pose.
  double cluster_angle_deg = 12;
  // Two poses are one when the mean heights of their drops' centers of mass agree within this,
  // meters, and the object rolls from the nearest drop of one to the nearest of the other along
  // the great circle between their up directions with its center of mass never farther than
  // this from the start's height (a 32-sided can rolls over its edges 0.16 mm up).
  double roll_height_tolerance_m = 0.001;
  // Poses held by fewer than this share of the settled drops are dropped, in [0, 1].
  double min_share = 0.03;
  // The object's material (as PhysicsObject's; the table is bullet_world.cc's).
  double mass_kg = 0.2;
  double friction = 0.6;
  double restitution = 0.1;
  // Rest test and time limits of each drop. Rest and confirmation are shorter than the scenes'
  // (one object alone on a table does not creep the way piles do; on the project's meshes the
  // poses found were the same with 0.5 s and 1 s) and save a tenth of the time.
  SettleOptions settle = [] {
    SettleOptions settle;
    settle.rest_duration_s = 0.3;
    settle.confirm_time_s = 0.25;
    return settle;
  }();
  // Threads for the drops, 0 = one per core; never changes the result.
  int threads = 0;
  // Throws InputError naming the field.
  void Check() const;
};

struct RestingPose {
  // The rest with its yaw removed: the smallest rotation that turns up_in_object to the table's
  // z (identity for an object resting as its mesh stands), then a lift that puts the mesh's
  // lowest vertex on the table (the origin at x = y = 0).
  Pose table_from_object;
  // The table's up direction in the object frame (unit): the cluster medoid's (the settled drop
  // closest, in the sum of angles, to the cluster's other drops).
  Eigen::Vector3d up_in_object = Eigen::Vector3d::UnitZ();
  // Share of the settled drops in this pose, in (0, 1], and their count.
  double share = 0;
  int drops = 0;
  // Largest angle between a member's up direction and up_in_object, degrees: small for a face,
  // up to 180 for a can rolled anywhere on its side.
  double spread_deg = 0;
  // Height of the object origin above the table in table_from_object, meters (minus the lowest
  // vertex's height below the origin once turned), and of the center of mass.
  double origin_height_m = 0;
  double center_of_mass_height_m = 0;
  // Median height of the mesh's lowest vertex in the settled drops of this pose, meters: about
  // zero (within the collision margin), a check that the rests lie on the table.
  double settled_lowest_point_m = 0;
};

struct RestingPoses {
  std::vector<RestingPose> poses;   // sorted by share, largest first (ties: first drop first)
  int drops = 0;                    // dropped
  int drops_settled = 0;            // of them at rest within the settle limits (the shares' base)
  int drops_in_small_clusters = 0;  // settled, in poses below min_share
};

// The resting poses of a mesh, colliding as `collision` (ComputeCollisionModel(mesh) when null).
// Throws InputError on bad options or a mesh without triangles.
RestingPoses FindRestingPoses(const Mesh& mesh, const CollisionModel* collision,
                              const RestingPoseOptions& options, std::uint64_t seed);

// table_from_object of the rest whose up direction in the object frame is up_in_object (unit):
// the smallest rotation that turns it to +z, a half turn about x for -z; then lifted so that the
// mesh's lowest vertex lies on z = 0.
Pose TableFromObjectResting(const Mesh& mesh, const Eigen::Vector3d& up_in_object);

}  // namespace posebench::sim
