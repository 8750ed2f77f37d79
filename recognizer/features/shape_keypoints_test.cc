// Shape keypoints on ray-cast depth: the shape index of known surfaces, no keypoint on a bare
// table, and keypoints of a box and an ellipsoid that repeat (same word, same frame on the
// object) when the camera moves.
#include "recognizer/features/shape_keypoints.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/error.h"
#include "recognizer/features/table_scene_test_util.h"

namespace posebench::recognizer {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(ShapeIndex, KnownSurfaces) {
  EXPECT_NEAR(ShapeIndex(20, 20), 1, 1e-12);     // a bowl seen from inside
  EXPECT_NEAR(ShapeIndex(-20, -20), -1, 1e-12);  // a cap seen from outside
  EXPECT_NEAR(ShapeIndex(20, -20), 0, 1e-12);    // a saddle
  EXPECT_NEAR(ShapeIndex(0, -20), -0.5, 1e-12);  // a ridge (a cylinder seen from outside)
}

TEST(ShapeWord, FlatHasNoWordAndBinsCoverTheRange) {
  const ShapeKeypointOptions options;
  EXPECT_EQ(ShapeWord(1, 0.5, 0, options), -1);
  std::vector<bool> seen(std::size_t(options.Words()), false);
  for (double k1 = -300; k1 <= 300; k1 += 3)
    for (double k2 = -300; k2 <= k1; k2 += 3)
      for (double coarse = -1; coarse <= 1; coarse += 0.1) {
        const int word = ShapeWord(k1, k2, coarse, options);
        ASSERT_LT(word, options.Words());
        if (word >= 0) seen[std::size_t(word)] = true;
      }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), true), options.Words());
}

TEST(ShapeKeypoints, BareTableHasNone) {
  const Eigen::Vector3d target(0, 0, 0.03);
  const RgbdFrame frame = RenderTable({}, CamLookingAt(target, 0.8, 0.3, 0.8));
  EXPECT_TRUE(ExtractShapeKeypoints(frame, ShapeKeypointOptions(), KeypointOptions()).empty());
}

// A box turned on the table and an ellipsoid beside it, seen from two cameras 15 deg apart.
std::vector<TableSolid> BoxAndEllipsoid() {
  return {{TableSolid::kBox, Eigen::Vector3d(0.16, 0.10, 0.12),
           Pose(So3Exp(Eigen::Vector3d(0, 0, 0.5)), Eigen::Vector3d(-0.05, -0.08, 0.06))},
          {TableSolid::kEllipsoid, Eigen::Vector3d(0.06, 0.04, 0.035),
           Pose(So3Exp(Eigen::Vector3d(0, 0, -0.3)), Eigen::Vector3d(0.05, 0.1, 0.035))}};
}

TEST(ShapeKeypoints, RepeatOnTheObjectsWhenTheCameraMoves) {
  const ShapeKeypointOptions options;
  const KeypointOptions edges;
  const Eigen::Vector3d target(0, 0, 0.05);
  const Pose cam_a = CamLookingAt(target, 0.8, 0.3, 0.8),
             cam_b = CamLookingAt(target, 0.8, 0.3 + 15 * kPi / 180, 0.8);
  const std::vector<ShapeKeypoint> a =
      ExtractShapeKeypoints(RenderTable(BoxAndEllipsoid(), cam_a), options, edges);
  const std::vector<ShapeKeypoint> b =
      ExtractShapeKeypoints(RenderTable(BoxAndEllipsoid(), cam_b), options, edges);
  ASSERT_GE(a.size(), 3u);
  ASSERT_GE(b.size(), 3u);
  // Keypoints of a with a keypoint of b within 1 cm in the world (ISS points move by a voxel or
  // two between views): at least half have its word and a frame within 25 deg.
  int near = 0, same = 0;
  for (const ShapeKeypoint& ka : a) {
    const Pose world_a = cam_a.Inverse() * ka.keypoint.cam_from_keypoint;
    const ShapeKeypoint* best = nullptr;
    double best_m = 0.01;
    for (const ShapeKeypoint& kb : b) {
      const double d =
          world_a.TranslationDistanceTo(cam_b.Inverse() * kb.keypoint.cam_from_keypoint);
      if (d < best_m) best_m = d, best = &kb;
    }
    if (!best) continue;
    ++near;
    const Pose world_b = cam_b.Inverse() * best->keypoint.cam_from_keypoint;
    // SHOT's x axis may flip sign between views (its disambiguation counts points on either
    // side): a turn of pi about z counts as the same frame.
    const Pose turned = world_b * Pose(So3Exp(Eigen::Vector3d(0, 0, kPi)), Eigen::Vector3d::Zero());
    const double angle =
        std::min(world_a.RotationAngleTo(world_b), world_a.RotationAngleTo(turned));
    if (best->word == ka.word && angle < 25 * kPi / 180) ++same;
  }
  std::printf(
      "shape keypoints: %zu and %zu in the two views, %d within 1 cm, %d of them with "
      "the same word and frame\n",
      a.size(), b.size(), near, same);
  EXPECT_GE(near, 3);
  EXPECT_GE(same * 2, near);
  // Every keypoint lies on a solid, none on the table.
  for (const ShapeKeypoint& k : a)
    EXPECT_GT((cam_a.Inverse() * k.keypoint.cam_from_keypoint.translation()).z(), 0.01);
  // Deterministic.
  const std::vector<ShapeKeypoint> again =
      ExtractShapeKeypoints(RenderTable(BoxAndEllipsoid(), cam_a), options, edges);
  ASSERT_EQ(again.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(again[i].word, a[i].word);
    EXPECT_EQ(again[i].keypoint.cam_from_keypoint.translation(),
              a[i].keypoint.cam_from_keypoint.translation());
  }
}

TEST(ShapeKeypointOptions, BadValuesNameTheField) {
  ShapeKeypointOptions options;
  options.voxel_m = 0;
  try {
    options.Check();
    FAIL() << "accepted voxel_m 0";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("voxel_m"), std::string::npos);
  }
}

}  // namespace
}  // namespace posebench::recognizer
