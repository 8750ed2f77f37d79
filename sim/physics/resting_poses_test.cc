#include "sim/physics/resting_poses.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/mesh_io.h"
#include "tests/support/test_support.h"

namespace posebench::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kDegPerRad = 180 / 3.14159265358979323846;

struct Found {
  Mesh mesh;
  RestingPoses rests;
  double seconds = 0;
};

// The resting poses of a mesh file with the default options, printed with the wall time.
Found FindAndPrint(const fs::path& path, const RestingPoseOptions& options = {},
                   std::uint64_t seed = 0) {
  Found found;
  found.mesh = LoadMesh(path);
  const auto start = std::chrono::steady_clock::now();
  found.rests = FindRestingPoses(found.mesh, nullptr, options, seed);
  found.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%s: %zu rests of %d drops (%d settled, %d in small clusters), %.2f s wall\n",
              path.filename().string().c_str(), found.rests.poses.size(), found.rests.drops,
              found.rests.drops_settled, found.rests.drops_in_small_clusters, found.seconds);
  for (const RestingPose& pose : found.rests.poses) {
    std::printf(
        "  share %5.1f %% (%3d)  up_in_object (%6.3f %6.3f %6.3f)  spread %5.1f deg  origin "
        "%.4f m  center of mass %.4f m  settled lowest %+.2f mm\n",
        100 * pose.share, pose.drops, pose.up_in_object.x(), pose.up_in_object.y(),
        pose.up_in_object.z(), pose.spread_deg, pose.origin_height_m, pose.center_of_mass_height_m,
        1000 * pose.settled_lowest_point_m);
  }
  return found;
}

fs::path ProjectMesh(const std::string& name) { return testing::SourceDir() / "meshes" / name; }

// What holds for every result: shares sorted and above the limit, the pose puts up_in_object
// to +z with the mesh on the table, and the rests lie on the table in the physics too.
void ExpectConsistent(const Found& found, const RestingPoseOptions& options) {
  const RestingPoses& rests = found.rests;
  ASSERT_FALSE(rests.poses.empty());
  EXPECT_GE(rests.drops_settled, 0.95 * rests.drops);
  int counted = rests.drops_in_small_clusters;
  for (std::size_t k = 0; k < rests.poses.size(); ++k) {
    const RestingPose& pose = rests.poses[k];
    counted += pose.drops;
    EXPECT_GE(pose.share, options.min_share);
    EXPECT_NEAR(pose.share, double(pose.drops) / rests.drops_settled, 1e-12);
    if (k > 0) {
      EXPECT_LE(pose.share, rests.poses[k - 1].share);
    }
    EXPECT_NEAR(pose.up_in_object.norm(), 1, 1e-9);
    const Eigen::Vector3d up_in_table = pose.table_from_object.rotation() * pose.up_in_object;
    EXPECT_NEAR(up_in_table.z(), 1, 1e-9);
    double lowest_m = 1e9;
    for (const auto& p : found.mesh.positions_m)
      lowest_m = std::min(lowest_m, (pose.table_from_object * p.cast<double>()).z());
    EXPECT_NEAR(lowest_m, 0, 1e-9);
    EXPECT_NEAR(pose.origin_height_m, pose.table_from_object.translation().z(), 0);
    // Within the collision margins of the table and the hulls.
    EXPECT_NEAR(pose.settled_lowest_point_m, 0, 0.002);
  }
  EXPECT_EQ(counted, rests.drops_settled);
}

// The index of the pose whose up direction is within max_deg of `up`, or -1.
int PoseWithUp(const RestingPoses& rests, const Eigen::Vector3d& up, double max_deg) {
  for (std::size_t k = 0; k < rests.poses.size(); ++k)
    if (std::acos(std::clamp(rests.poses[k].up_in_object.dot(up), -1.0, 1.0)) * kDegPerRad <=
        max_deg)
      return int(k);
  return -1;
}

TEST(RestingPosesTest, BoxRestsOnItsFaces) {
  const RestingPoseOptions options;
  const Found found = FindAndPrint(ProjectMesh("obj_01_box.glb"), options);
  ExpectConsistent(found, options);
  // 23.6 x 7.4 x 28.5 cm: at most the six faces; the two large ones (+-y) take most drops.
  EXPECT_LE(found.rests.poses.size(), 6u);
  EXPECT_GE(found.rests.poses.size(), 4u);
  for (const RestingPose& pose : found.rests.poses) {
    EXPECT_NEAR(pose.up_in_object.cwiseAbs().maxCoeff(), 1, 1e-3) << "not on a face";
    EXPECT_LT(pose.spread_deg, 2);
  }
  EXPECT_GE(PoseWithUp(found.rests, Eigen::Vector3d::UnitY(), 2), 0);
  EXPECT_GE(PoseWithUp(found.rests, -Eigen::Vector3d::UnitY(), 2), 0);
  EXPECT_NEAR(std::abs(found.rests.poses[0].up_in_object.y()), 1, 1e-3);
  EXPECT_NEAR(std::abs(found.rests.poses[1].up_in_object.y()), 1, 1e-3);
  // Lying on the large face, the origin (the box center) is half the depth up.
  EXPECT_NEAR(found.rests.poses[0].origin_height_m, found.mesh.BoundingBox().sizes().y() / 2, 1e-6);
}

TEST(RestingPosesTest, CanStandsLiesUpsideDownOrOnItsSide) {
  const RestingPoseOptions options;
  const Found found = FindAndPrint(ProjectMesh("obj_02_can.glb"), options);
  ExpectConsistent(found, options);
  ASSERT_EQ(found.rests.poses.size(), 3u);
  const int upright = PoseWithUp(found.rests, Eigen::Vector3d::UnitZ(), 3);
  const int upside_down = PoseWithUp(found.rests, -Eigen::Vector3d::UnitZ(), 3);
  ASSERT_GE(upright, 0);
  ASSERT_GE(upside_down, 0);
  const int side = 3 - upright - upside_down;
  ASSERT_TRUE(side >= 0 && side < 3 && side != upright && side != upside_down);
  // On its side: the axis lies flat, rolled anywhere about it (one pose, a ring of up directions).
  EXPECT_NEAR(found.rests.poses[side].up_in_object.z(), 0, 0.02);
  EXPECT_GT(found.rests.poses[side].spread_deg, 30);
  EXPECT_EQ(side, 0) << "a can 12.4 cm tall and 6.6 cm wide lands on its side most often";
  EXPECT_TRUE(found.rests.poses[upright].table_from_object.rotation().isApprox(
      Eigen::Quaterniond::Identity(), 1e-3));
}

TEST(RestingPosesTest, MugRestsUprightUpsideDownAndOnItsSide) {
  const RestingPoseOptions options;
  const Found found = FindAndPrint(ProjectMesh("obj_05_mug.glb"), options);
  ExpectConsistent(found, options);
  EXPECT_GE(PoseWithUp(found.rests, Eigen::Vector3d::UnitZ(), 3), 0);
  EXPECT_GE(PoseWithUp(found.rests, -Eigen::Vector3d::UnitZ(), 3), 0);
  // Lying on its side: rolling friction holds it anywhere from handle left over handle up to
  // handle right (its center of mass lies near the body's axis), one pose with a wide spread.
  int lying = 0;
  for (const RestingPose& pose : found.rests.poses) {
    if (std::abs(pose.up_in_object.z()) > 0.1) continue;
    ++lying;
    EXPECT_GT(pose.spread_deg, 60);
  }
  EXPECT_EQ(lying, 1);
  // Open at the top: the center of mass is lower standing than upside down.
  const RestingPose& upright =
      found.rests.poses[PoseWithUp(found.rests, Eigen::Vector3d::UnitZ(), 3)];
  const RestingPose& upside_down =
      found.rests.poses[PoseWithUp(found.rests, -Eigen::Vector3d::UnitZ(), 3)];
  EXPECT_LT(upright.center_of_mass_height_m, upside_down.center_of_mass_height_m - 0.005);
}

TEST(RestingPosesTest, SameResultOnAnyThreadCount) {
  RestingPoseOptions one;
  one.drops = 48;
  one.threads = 1;
  RestingPoseOptions two = one;
  two.threads = 2;
  const Mesh mesh = LoadMesh(ProjectMesh("obj_05_mug.glb"));
  const CollisionModel collision = ComputeCollisionModel(mesh);
  const RestingPoses a = FindRestingPoses(mesh, &collision, one, 7);
  const RestingPoses b = FindRestingPoses(mesh, &collision, two, 7);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  EXPECT_EQ(a.drops_settled, b.drops_settled);
  EXPECT_EQ(a.drops_in_small_clusters, b.drops_in_small_clusters);
  for (std::size_t k = 0; k < a.poses.size(); ++k) {
    const auto same = [](const auto& x, const auto& y) {
      return std::memcmp(&x, &y, sizeof x) == 0;
    };
    EXPECT_TRUE(
        same(a.poses[k].table_from_object.ToMatrix(), b.poses[k].table_from_object.ToMatrix()));
    EXPECT_TRUE(same(a.poses[k].up_in_object, b.poses[k].up_in_object));
    EXPECT_EQ(a.poses[k].drops, b.poses[k].drops);
    EXPECT_TRUE(same(a.poses[k].settled_lowest_point_m, b.poses[k].settled_lowest_point_m));
  }
  // Another seed drops other orientations (the same poses, other counts or medoids).
  const RestingPoses c = FindRestingPoses(mesh, &collision, one, 8);
  bool differs = c.poses.size() != a.poses.size();
  for (std::size_t k = 0; !differs && k < a.poses.size(); ++k)
    differs =
        c.poses[k].drops != a.poses[k].drops || c.poses[k].up_in_object != a.poses[k].up_in_object;
  EXPECT_TRUE(differs);
}

TEST(RestingPosesTest, UpsideDownIsAHalfTurnAboutX) {
  const Mesh mesh = LoadMesh(ProjectMesh("obj_02_can.glb"));
  const Pose down = TableFromObjectResting(mesh, -Eigen::Vector3d::UnitZ());
  EXPECT_TRUE(down.rotation().isApprox(
      Eigen::Quaterniond(Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX())),
      1e-12));
  // "side" of the turntable: +y up is a quarter turn about x.
  const Pose side = TableFromObjectResting(mesh, Eigen::Vector3d::UnitY());
  EXPECT_TRUE(side.rotation().isApprox(
      Eigen::Quaterniond(Eigen::AngleAxisd(3.14159265358979323846 / 2, Eigen::Vector3d::UnitX())),
      1e-12));
}

TEST(RestingPosesTest, BadOptionsNameTheField) {
  const Mesh mesh = LoadMesh(ProjectMesh("obj_01_box.glb"));
  const auto message_of = [&](const RestingPoseOptions& options) -> std::string {
    try {
      FindRestingPoses(mesh, nullptr, options, 0);
    } catch (const InputError& error) {
      return error.what();
    }
    return "";
  };
  RestingPoseOptions o;
  o.drops = 0;
  EXPECT_NE(message_of(o).find("drops: must be at least 1"), std::string::npos);
  o = {};
  o.cluster_angle_deg = 90;
  EXPECT_NE(message_of(o).find("cluster_angle_deg"), std::string::npos);
  o = {};
  o.min_share = 1.5;
  EXPECT_NE(message_of(o).find("min_share"), std::string::npos);
  o = {};
  o.settle.time_step_s = 0;
  EXPECT_NE(message_of(o).find("time_step_s"), std::string::npos);
  EXPECT_THROW(FindRestingPoses(Mesh(), nullptr, RestingPoseOptions(), 0), InputError);
}

// The YCB models of ../shared/meshes: printed (rests, shares, seconds), checked for consistency.
TEST(RestingPosesSharedTest, YcbModels) {
  POSEBENCH_REQUIRE_SHARED_MESHES(shared);
  const RestingPoseOptions options;
  int found_models = 0;
  for (const char* name : {"ycb-003_cracker_box", "ycb-004_sugar_box", "ycb-005_tomato_soup_can",
                           "ycb-006_mustard_bottle", "ycb-010_potted_meat_can"}) {
    const fs::path path = shared / name / "textured.obj";
    if (!fs::exists(path)) continue;
    ++found_models;
    std::printf("%s ", name);
    ExpectConsistent(FindAndPrint(path, options), options);
  }
  if (found_models == 0) GTEST_SKIP() << "no YCB model in " << shared;
}

}  // namespace
}  // namespace posebench::sim
