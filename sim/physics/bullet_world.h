#pragma once
// Bullet rigid-body physics that settles cluttered scenes, behind this header so that no Bullet
// header leaks out of sim/ (everything Bullet lives in bullet_world.cc).
//
// Frames: world z is up; the table top is the plane z = 0. Every Pose here is world_from_object
// (x_in_world = R x_in_object + t), in the object frame of the mesh as given, so the exported
// poses are exactly the ones a renderer applies to the same meshes.
//
// Collision: each object is a compound of convex hulls. ComputeCollisionModel splits a mesh by
// axis-aligned planes (greedy, largest hull-vs-solid volume excess first) until every piece is
// nearly convex, so a convex object keeps one hull and a mug keeps its cavity open. Hulls are
// shrunk by the collision margin (ConvexDecompositionOptions::collision_margin_m).
//
// Determinism: a new btDiscreteDynamicsWorld per run, fixed step, one substep, one thread, fixed
// solver seed; random drops from std::mt19937_64 raw output only. Same inputs, same poses.

#include <cstdint>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/mesh.h"
#include "core/pose.h"

namespace posebench::sim {

// The Bullet version this build links, e.g. "3.24".
std::string BulletVersionString();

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
CollisionModel ComputeCollisionModel(const Mesh& mesh, const ConvexDecompositionOptions& options =
                                                           ConvexDecompositionOptions());

// Whether x_in_object lies inside any hull of the model (a hollow mug's inside does not).
bool CollisionModelContains(const CollisionModel& model, const Eigen::Vector3d& x_in_object);

struct PhysicsObject {
  std::shared_ptr<const Mesh> mesh;
  // Optional precomputed collision model; computed from mesh (once per distinct mesh pointer
  // in a call) when null.
  std::shared_ptr<const CollisionModel> collision;
  double mass_kg = 0.2;
  double friction = 0.6;
  double restitution = 0.1;
  // Drop from this pose instead of a random one (still raised when it overlaps earlier objects).
  std::optional<Pose> world_from_object_initial;
};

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

struct DropRegion {
  // Where object origins are dropped, world x and y, meters.
  Eigen::AlignedBox2d xy_m{Eigen::Vector2d(-0.3, -0.2), Eigen::Vector2d(0.3, 0.2)};
  // Height of the lowest point of each object above the support surface, meters.
  double min_height_m = 0.02;
  double max_height_m = 0.15;
  // Uniformly random rotations; otherwise upright (object z up) with a random yaw.
  bool random_orientation = true;
  // Drop one object every drop_interval_s; otherwise all at once (at heights raised as needed
  // so that no two start overlapping).
  bool one_after_another = true;
  double drop_interval_s = 0.2;
  // Throws InputError naming the field.
  void Check() const;
};

struct SettleOptions {
  // Fixed simulation step, seconds (one substep).
  double time_step_s = 1.0 / 240;
  // At rest: every body below these speeds for rest_duration_s of simulated time. A speed is the
  // pose change over 0.05 s (translation of the body origin, rotation angle) divided by 0.05 s.
  double rest_linear_speed_mps = 0.005;
  double rest_angular_speed_radps = 0.05;
  double rest_duration_s = 0.5;
  // Simulated time cap per attempt, seconds; then the scene is retried with the next seed.
  double max_time_s = 10;
  // Retries after the first attempt (seed + 1, seed + 2, ...).
  int max_retries = 5;
  // Confirmation of rest: once the speeds pass the rest test, the same world runs this much
  // longer with sleeping off, and the attempt is settled only if no object moved more than the
  // two limits in that time; otherwise the simulation goes on (within max_time_s) until the
  // next rest and confirmation. The poses returned are those from the start of the confirmation
  // that passed, so "one more second moves no object by more than 1 mm or 1 deg" holds for them
  // by construction. 0 s skips the confirmation.
  double confirm_time_s = 1;
  double confirm_max_translation_m = 0.001;
  double confirm_max_rotation_rad = std::numbers::pi / 180;
  // Throws InputError naming the field.
  void Check() const;
};

struct SettleResult {
  std::vector<Pose> world_from_object;  // one per object, in the order given
  int retries = 0;                      // attempts that failed before this one
  // Why each failed attempt was given up, in order (the returned one too when settled is
  // false), e.g. "seed 12: object 3 fell off the support after 0.81 s" or
  // "seed 13: not at rest after 10 s (object 7 at 0.006 m/s, 0.02 rad/s)" or
  // "seed 14: not at rest after 10 s (object 2 moved 1.6 mm, 0.4 deg in the last 1 s confirmation)".
  std::vector<std::string> failed_attempts;
  std::uint64_t seed_used = 0;          // seed of the attempt returned
  double simulated_time_s = 0;          // of the attempt returned
  std::int64_t steps = 0;               // simulation steps of the attempt returned
  double max_penetration_m = 0;         // deepest contact among the final poses (>= 0)
  bool settled = false;                 // false: every attempt hit max_time_s (last one returned)
  // The largest translation (m) and rotation (rad) of any object during the confirmation that
  // passed (0 when settled is false or confirm_time_s is 0), and how many confirmations of the
  // returned attempt failed before it.
  double confirm_max_translation_m = 0;
  double confirm_max_rotation_rad = 0;
  int failed_confirmations = 0;
};

// Drops the objects onto the support and simulates until all are at rest. Throws InputError on
// bad options, CheckError on objects without a mesh or with a non-positive mass.
SettleResult SettleObjects(const std::vector<PhysicsObject>& objects, const Support& support,
                           const DropRegion& region, const SettleOptions& options,
                           std::uint64_t seed);

// Deepest penetration (meters, >= 0) among Bullet's contact points of the objects at these
// poses, between object pairs only (include_support = false) or also against the support.
double MaxPenetrationM(const std::vector<PhysicsObject>& objects, const Support& support,
                       const std::vector<Pose>& world_from_object, const SettleOptions& options,
                       bool include_support = false);

// Starts a fresh world from these poses at rest (no contact history, bodies never sleep) and
// simulates duration_s; returns the new poses.
std::vector<Pose> SimulateFurther(const std::vector<PhysicsObject>& objects,
                                  const Support& support,
                                  const std::vector<Pose>& world_from_object, double duration_s,
                                  const SettleOptions& options);

// Baseline for the benchmark: CPU seconds to run `steps` steps of a world with these bodies at
// these poses, all put to sleep (the fixed per-step cost of the world).
double SleepingWorldCpuSeconds(const std::vector<PhysicsObject>& objects, const Support& support,
                               const std::vector<Pose>& world_from_object, std::int64_t steps,
                               const SettleOptions& options);

}  // namespace posebench::sim
