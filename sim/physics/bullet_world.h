#pragma once
// Bullet rigid-body physics that settles cluttered scenes, behind this header so that no Bullet
// header leaks out of sim/ (everything Bullet lives in bullet_world.cc).
//
// Frames: world z is up; the table top is the plane z = 0. Every Pose here is world_from_object
// (x_in_world = R x_in_object + t), in the object frame of the mesh as given, so the exported
// poses are exactly the ones a renderer applies to the same meshes.
//
// Collision: each object is a compound of the convex hulls of its CollisionModel
// (convex_decomposition.h); the support is the boxes of sim/shapes/support.h.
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
#include "sim/physics/convex_decomposition.h"
#include "sim/shapes/support.h"

namespace posebench::sim {

// The Bullet version this build links, e.g. "3.24".
std::string BulletVersionString();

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
  // "seed 14: not at rest after 10 s (object 2 moved 1.6 mm, 0.4 deg in the last 1 s
  // confirmation)".
  std::vector<std::string> failed_attempts;
  std::uint64_t seed_used = 0;   // seed of the attempt returned
  double simulated_time_s = 0;   // of the attempt returned
  std::int64_t steps = 0;        // simulation steps of the attempt returned
  double max_penetration_m = 0;  // deepest contact among the final poses (>= 0)
  bool settled = false;          // false: every attempt hit max_time_s (last one returned)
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
std::vector<Pose> SimulateFurther(const std::vector<PhysicsObject>& objects, const Support& support,
                                  const std::vector<Pose>& world_from_object, double duration_s,
                                  const SettleOptions& options);

// Baseline for the benchmark: CPU seconds to run `steps` steps of a world with these bodies at
// these poses, all put to sleep (the fixed per-step cost of the world).
double SleepingWorldCpuSeconds(const std::vector<PhysicsObject>& objects, const Support& support,
                               const std::vector<Pose>& world_from_object, std::int64_t steps,
                               const SettleOptions& options);

}  // namespace posebench::sim
