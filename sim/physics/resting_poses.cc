#include "sim/physics/resting_poses.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <numeric>
#include <utility>

#include "core/error.h"
#include "core/parallel.h"
#include "core/random.h"
#include "sim/physics/convex_decomposition_internal.h"
#include "sim/shapes/option_checks.h"
#include "sim/shapes/support.h"

namespace posebench::sim {

using internal::CheckPositive;
using internal::ThrowField;

void RestingPoseOptions::Check() const {
  if (drops < 1) ThrowField("drops", "must be at least 1");
  if (!(drop_height_m >= 0) || !std::isfinite(drop_height_m))
    ThrowField("drop_height_m", "must be >= 0");
  if (!(cluster_angle_deg > 0 && cluster_angle_deg < 90))
    ThrowField("cluster_angle_deg", "must be in (0, 90) degrees");
  CheckPositive("roll_height_tolerance_m", roll_height_tolerance_m);
  if (!(min_share >= 0 && min_share <= 1)) ThrowField("min_share", "must be in [0, 1]");
  CheckPositive("mass_kg", mass_kg);
  if (!(friction >= 0) || !std::isfinite(friction)) ThrowField("friction", "must be >= 0");
  if (!(restitution >= 0 && restitution <= 1)) ThrowField("restitution", "must be in [0, 1]");
  settle.Check();
  if (threads < 0) ThrowField("threads", "must be >= 0");
}

namespace {

// Lowest vertex of the mesh under a pose, meters.
double LowestZ(const Mesh& mesh, const Pose& table_from_object) {
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& p : mesh.positions_m)
    lowest = std::min(lowest, (table_from_object * p.cast<double>()).z());
  return lowest;
}

// Angle between two unit vectors, radians (atan2 keeps small angles exact).
double AngleRad(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Union-find root with path halving.
int Root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// The members of each union-find set, sets in the order of their first member.
std::vector<std::vector<int>> Groups(std::vector<int>& parent) {
  std::vector<std::vector<int>> groups;
  std::vector<int> group_of_root(parent.size(), -1);
  for (int a = 0; a < static_cast<int>(parent.size()); ++a) {
    const int root = Root(parent, a);
    if (group_of_root[root] < 0) {
      group_of_root[root] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[group_of_root[root]].push_back(a);
  }
  return groups;
}

// The member whose up direction has the smallest sum of angles to the others' (the first such
// one): a real rest of the physics, which a mean of a ring of up directions would not be.
int Medoid(const std::vector<Eigen::Vector3d>& up, const std::vector<int>& members) {
  int medoid = members.front();
  double best_sum = std::numeric_limits<double>::infinity();
  for (int a : members) {
    double sum = 0;
    for (int b : members) sum += AngleRad(up[a], up[b]);
    if (sum < best_sum) best_sum = sum, medoid = a;
  }
  return medoid;
}

// The members of a and b whose up directions are closest (the first such pair).
std::pair<int, int> ClosestPair(const std::vector<Eigen::Vector3d>& up, const std::vector<int>& a,
                                const std::vector<int>& b) {
  std::pair<int, int> closest(a.front(), b.front());
  double best = -2;
  for (int i : a)
    for (int j : b)
      if (const double cosine = up[i].dot(up[j]); cosine > best) best = cosine, closest = {i, j};
  return closest;
}

// What the roll test needs: the collision hulls' vertices (what touches the table in the
// physics) and the center of mass of their solid (uniform density, as bullet_world.cc has it).
struct RollGeometry {
  std::vector<Eigen::Vector3d> vertices_in_object;
  Eigen::Vector3d center_of_mass_in_object = Eigen::Vector3d::Zero();
};

RollGeometry MakeRollGeometry(const CollisionModel& model) {
  RollGeometry geometry;
  internal::Moments total;
  for (const auto& vertices : model.hull_vertices_m) {
    const internal::Moments m = internal::HullMoments(internal::ComputeHull(vertices));
    total.volume += m.volume;
    total.first += m.first;
    geometry.vertices_in_object.insert(geometry.vertices_in_object.end(), vertices.begin(),
                                       vertices.end());
  }
  POSEBENCH_CHECK(total.volume > 0) << "collision model without volume";
  geometry.center_of_mass_in_object = total.first / total.volume;
  return geometry;
}

// Height of the center of mass above the table when the object rests with up_in_object (unit)
// up: its height along up above the lowest vertex (independent of the yaw).
double CenterOfMassHeightM(const RollGeometry& geometry, const Eigen::Vector3d& up_in_object) {
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& v : geometry.vertices_in_object) lowest = std::min(lowest, v.dot(up_in_object));
  return geometry.center_of_mass_in_object.dot(up_in_object) - lowest;
}

// Whether the object rolls from up direction a to b (unit) along the great circle between them
// with its center of mass within tolerance_m of both ends' height, sampled every degree. Nearly
// opposite directions have no one great circle between them: never.
bool RollsBetween(const RollGeometry& geometry, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  double tolerance_m) {
  constexpr double kMaxArcRad = 170 * std::numbers::pi / 180;
  const double arc_rad = AngleRad(a, b);
  if (arc_rad > kMaxArcRad) return false;
  const double height_a_m = CenterOfMassHeightM(geometry, a);
  if (std::abs(CenterOfMassHeightM(geometry, b) - height_a_m) > tolerance_m) return false;
  const Eigen::Vector3d axis = a.cross(b).normalized();
  const int steps = std::max(1, static_cast<int>(std::ceil(arc_rad * 180 / std::numbers::pi)));
  for (int s = 1; s < steps; ++s) {
    const Eigen::Vector3d u = Eigen::AngleAxisd(arc_rad * s / steps, axis) * a;
    if (std::abs(CenterOfMassHeightM(geometry, u) - height_a_m) > tolerance_m) return false;
  }
  return true;
}

}  // namespace

Pose TableFromObjectResting(const Mesh& mesh, const Eigen::Vector3d& up_in_object) {
  const Eigen::Vector3d up = up_in_object.normalized();
  // FromTwoVectors picks an arbitrary axis for opposite vectors; a half turn about x is the
  // one a person reads as "upside down" (and the same on every platform).
  const Eigen::Quaterniond table_from_object_rotation =
      up.z() < -1 + 1e-12
          ? Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()))
          : Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ());
  const Pose turned(table_from_object_rotation, Eigen::Vector3d::Zero());
  return Pose(table_from_object_rotation, Eigen::Vector3d(0, 0, -LowestZ(mesh, turned)));
}

RestingPoses FindRestingPoses(const Mesh& mesh, const CollisionModel* collision,
                              const RestingPoseOptions& options, std::uint64_t seed) {
  options.Check();
  if (mesh.positions_m.empty() || mesh.triangles.empty())
    throw InputError("FindRestingPoses: the mesh has no triangles");
  PhysicsObject object;
  object.collision = collision
                         ? std::make_shared<const CollisionModel>(*collision)
                         : std::make_shared<const CollisionModel>(ComputeCollisionModel(mesh));
  object.mass_kg = options.mass_kg;
  object.friction = options.friction;
  object.restitution = options.restitution;
  // A table large enough that a rolling can stops on it, the drop over its center.
  Support support;
  support.kind = Support::Kind::kTable;
  support.table_size_m = Eigen::Vector2d(4, 4);
  DropRegion region;
  region.xy_m = Eigen::AlignedBox2d(Eigen::Vector2d(-1e-3, -1e-3), Eigen::Vector2d(1e-3, 1e-3));
  region.min_height_m = region.max_height_m = options.drop_height_m;
  region.random_orientation = true;
  region.one_after_another = false;

  // One world per drop, each writing its own slot.
  std::vector<SettleResult> settled(options.drops);
  ParallelFor(options.drops, ResolveThreadCount(options.threads), [&](int i) {
    settled[i] = SettleObjects({object}, support, region, options.settle,
                               DeriveSeed(seed, static_cast<std::uint64_t>(i)));
  });

  RestingPoses result;
  result.drops = options.drops;
  std::vector<Eigen::Vector3d> up;  // table z in the object frame
  std::vector<double> lowest_m;     // lowest mesh vertex at rest
  for (int i = 0; i < options.drops; ++i) {
    if (!settled[i].settled) continue;
    const Pose& table_from_object = settled[i].world_from_object.front();
    up.push_back(table_from_object.rotation().inverse() * Eigen::Vector3d::UnitZ());
    lowest_m.push_back(LowestZ(mesh, table_from_object));
  }
  const int n = static_cast<int>(up.size());
  result.drops_settled = n;
  if (n == 0) return result;

  // Single linkage: a pair within the angle joins their clusters.
  const double link_rad = options.cluster_angle_deg * std::numbers::pi / 180;
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      if (AngleRad(up[a], up[b]) <= link_rad) parent[Root(parent, b)] = Root(parent, a);
  std::vector<std::vector<int>> clusters = Groups(parent);

  // Then clusters the object rolls between at a constant height of its center of mass.
  const RollGeometry roll = MakeRollGeometry(*object.collision);
  std::vector<int> cluster_parent(clusters.size());
  std::iota(cluster_parent.begin(), cluster_parent.end(), 0);
  // Sum of the members' center-of-mass heights and their count, per merged group (at its root):
  // groups merge only at the same mean height, so that small steps along a slope (a mug rolled
  // from its handle's side towards the top) do not chain into one pose.
  std::vector<double> height_sum_m(clusters.size(), 0);
  std::vector<int> height_count(clusters.size(), 0);
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    for (int a : clusters[c]) height_sum_m[c] += CenterOfMassHeightM(roll, up[a]);
    height_count[c] = static_cast<int>(clusters[c].size());
  }
  for (std::size_t a = 0; a < clusters.size(); ++a) {
    for (std::size_t b = a + 1; b < clusters.size(); ++b) {
      const int root_a = Root(cluster_parent, int(a)), root_b = Root(cluster_parent, int(b));
      if (root_a == root_b) continue;
      if (std::abs(height_sum_m[root_a] / height_count[root_a] -
                   height_sum_m[root_b] / height_count[root_b]) > options.roll_height_tolerance_m)
        continue;
      // Rolled from the nearest ends of the two: the parts of a ring (a can on its side) can
      // lie opposite each other, where no one great circle joins their medoids.
      const auto [i, j] = ClosestPair(up, clusters[a], clusters[b]);
      if (!RollsBetween(roll, up[i], up[j], options.roll_height_tolerance_m)) continue;
      cluster_parent[root_b] = root_a;
      height_sum_m[root_a] += height_sum_m[root_b];
      height_count[root_a] += height_count[root_b];
    }
  }
  std::vector<std::vector<int>> merged;
  for (const auto& group : Groups(cluster_parent)) {
    std::vector<int> members;
    for (int c : group) members.insert(members.end(), clusters[c].begin(), clusters[c].end());
    std::sort(members.begin(), members.end());  // drop order, for the medoid's ties
    merged.push_back(std::move(members));
  }
  // Largest first; equal sizes in the order of their first drop (Groups keeps that order).
  std::stable_sort(merged.begin(), merged.end(),
                   [](const auto& x, const auto& y) { return x.size() > y.size(); });

  for (const auto& members : merged) {
    const double share = static_cast<double>(members.size()) / n;
    if (share < options.min_share) {
      result.drops_in_small_clusters += static_cast<int>(members.size());
      continue;
    }
    const int medoid = Medoid(up, members);
    RestingPose pose;
    pose.up_in_object = up[medoid];
    pose.table_from_object = TableFromObjectResting(mesh, up[medoid]);
    pose.share = share;
    pose.drops = static_cast<int>(members.size());
    std::vector<double> lows;
    for (int a : members) {
      pose.spread_deg =
          std::max(pose.spread_deg, AngleRad(up[a], up[medoid]) * 180 / std::numbers::pi);
      lows.push_back(lowest_m[a]);
    }
    std::nth_element(lows.begin(), lows.begin() + lows.size() / 2, lows.end());
    pose.settled_lowest_point_m = lows[lows.size() / 2];
    pose.origin_height_m = pose.table_from_object.translation().z();
    pose.center_of_mass_height_m = CenterOfMassHeightM(roll, up[medoid]);
    result.poses.push_back(pose);
  }
  return result;
}

}  // namespace posebench::sim
