// Seed 001's global features on synthetic depth: a box on a table is one segment above the
// removed plane, its principal extents give the word, its four frames differ by the axis signs,
// and the votes of the same box seen from elsewhere agree in the object frame.
#include "recognizer/features/global_features.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/error.h"
#include "recognizer/features/table_scene_test_util.h"

namespace posebench::recognizer {
namespace {

// A box of size (sx, sy, sz) standing on the table at the origin.
RgbdFrame TableWithBox(const Eigen::Vector3d& size_m, const Pose& cam_from_world) {
  return RenderTable({{TableSolid::kBox, size_m,
                       Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, size_m.z() / 2))}},
                     cam_from_world);
}

Pose LookingDownAt45(double azimuth_rad) {
  return CamLookingAt(Eigen::Vector3d(0, 0, 0.05), 0.8, azimuth_rad, M_PI / 4);
}

TEST(GlobalFeaturesTest, ABoxOnATableIsOneSegmentWithItsExtents) {
  const GlobalFeatureOptions options;
  const Eigen::Vector3d size(0.06, 0.10, 0.16);
  const Pose cam_from_world = LookingDownAt45(0.3);
  const RgbdFrame frame = TableWithBox(size, cam_from_world);
  const auto segments = FrameSegments(frame, cv::Mat(), options);
  ASSERT_EQ(segments.size(), 1u) << "the table is removed, the box remains";
  const std::vector<GlobalVote> votes = SegmentVotes(segments[0], frame.intrinsics, options);
  ASSERT_EQ(votes.size(), 4u);
  // The visible part of the box spans most of its height: the first extent's bin is near 0.16 m.
  const int first_bin = votes[0].word / options.bins;
  EXPECT_GE(first_bin, 6);
  EXPECT_LE(first_bin, 9);
  for (const GlobalVote& v : votes) {
    EXPECT_EQ(v.word, votes[0].word);
    EXPECT_NEAR(v.cam_from_segment.rotation().toRotationMatrix().determinant(), 1, 1e-9);
    EXPECT_LT((v.cam_from_segment.translation() - votes[0].cam_from_segment.translation()).norm(),
              1e-12);
  }
  // Frames of one segment: the same axes up to sign, so 180 deg apart from the first.
  for (int k = 1; k < 4; ++k)
    EXPECT_NEAR(votes[0].cam_from_segment.RotationAngleTo(votes[k].cam_from_segment), M_PI, 1e-6);
  // The centroid lies inside the box, in the world.
  const Eigen::Vector3d c = cam_from_world.Inverse() * votes[0].cam_from_segment.translation();
  EXPECT_LT(std::abs(c.x()), size.x() / 2);
  EXPECT_LT(std::abs(c.y()), size.y() / 2);
  EXPECT_GT(c.z(), 0);
  EXPECT_LT(c.z(), size.z());
}

TEST(GlobalFeaturesTest, AMaskGivesItsPointsAndSmallSegmentsDoNotVote) {
  GlobalFeatureOptions options;
  const RgbdFrame frame = TableWithBox({0.06, 0.10, 0.16}, LookingDownAt45(1.0));
  cv::Mat mask(frame.depth_m.size(), CV_8U, cv::Scalar(0));
  mask(cv::Rect(300, 200, 10, 10)).setTo(1);  // 25 strided points: below min_points
  const auto segments = FrameSegments(frame, mask, options);
  ASSERT_EQ(segments.size(), 1u);
  EXPECT_EQ(segments[0].size(), 25u);
  EXPECT_TRUE(SegmentVotes(segments[0], frame.intrinsics, options).empty());
  options.min_points = 2;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace posebench::recognizer
