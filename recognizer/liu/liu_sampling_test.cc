#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <set>

#include "core/random.h"
#include "recognizer/features/organized_cloud.h"
#include "recognizer/features/table_scene_test_util.h"
#include "recognizer/liu/liu_sampling.h"

namespace posebench::recognizer {
namespace {

double MinimumSpacing(const std::vector<Eigen::Vector3f>& points, const std::vector<int>& chosen) {
  double best = 1e30;
  for (std::size_t i = 0; i < chosen.size(); ++i)
    for (std::size_t j = i + 1; j < chosen.size(); ++j)
      best = std::min(
          best, double((points[std::size_t(chosen[i])] - points[std::size_t(chosen[j])]).norm()));
  return best;
}

TEST(LiuSamplingTest, FarthestPointSamplingTakesTheEndsFirstAndTiesTheLowestIndex) {
  std::vector<Eigen::Vector3f> line;
  for (int i = 0; i <= 10; ++i) line.emplace_back(float(i), 0.0f, 0.0f);
  // From 5 (the middle): 0 and 10 are equally far, the lower index wins; then 10; then the
  // midpoints 2 or 3 (2 lower), 7 or 8.
  EXPECT_EQ(FarthestPointSample(line, 4, 5), (std::vector<int>{5, 0, 10, 2}));
  EXPECT_EQ(FarthestPointSample(line, 3, 0), (std::vector<int>{0, 10, 5}));
  EXPECT_EQ(FarthestPointSample(line, 20, 0).size(), 11u);

  // On a random cloud FPS spreads its samples: a larger minimum spacing than random sampling.
  std::mt19937_64 rng(1);
  std::vector<Eigen::Vector3f> cloud;
  for (int i = 0; i < 3000; ++i)
    cloud.emplace_back(float(Uniform01(rng)), float(Uniform01(rng)), float(Uniform01(rng)));
  const std::vector<int> fps = FarthestPointSample(cloud, 64);
  const std::vector<int> rs = RandomSample(3000, 64, 9);
  EXPECT_EQ(std::set<int>(fps.begin(), fps.end()).size(), 64u);
  EXPECT_EQ(std::set<int>(rs.begin(), rs.end()).size(), 64u);
  const double fps_spacing = MinimumSpacing(cloud, fps), rs_spacing = MinimumSpacing(cloud, rs);
  std::printf("minimum spacing of 64 of 3000 points: FPS %.3f, RS %.3f\n", fps_spacing, rs_spacing);
  EXPECT_GT(fps_spacing, 3.0 * rs_spacing);
  EXPECT_EQ(RandomSample(3000, 64, 9), rs);
  EXPECT_NE(RandomSample(3000, 64, 10), rs);
}

struct Scene {
  RgbdFrame frame;
  OrganizedCloud cloud;
};

Scene BoxOnTable() {
  Scene s;
  TableSolid box;
  box.size_m = Eigen::Vector3d(0.12, 0.08, 0.10);
  box.world_from_solid = Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.02, -0.01, 0.05));
  s.frame = RenderTable({box}, CamLookingAt(Eigen::Vector3d(0, 0, 0.05), 0.7, 0.4, 0.6));
  s.frame.color_bgr = cv::Mat(s.frame.depth_m.size(), CV_8UC3, cv::Scalar(30, 120, 240));
  s.cloud = ComputeOrganizedCloud(s.frame.depth_m, s.frame.intrinsics, 0.1, 4.5);
  return s;
}

TEST(LiuSamplingTest, GroupingIsTheBallOfTheView) {
  const Scene s = BoxOnTable();
  const std::vector<int> candidates = KeypointCandidates(s.cloud, cv::Mat(), 3);
  ASSERT_GT(candidates.size(), 1000u);
  for (const int c : candidates) EXPECT_TRUE(s.cloud.valid[std::size_t(c)]);
  const std::vector<int> keypoints = FarthestPointSample(
      [&] {
        std::vector<Eigen::Vector3f> p;
        for (const int c : candidates) p.push_back(s.cloud.points[std::size_t(c)]);
        return p;
      }(),
      20);
  for (const float radius : {0.01f, 0.03f, 0.08f}) {
    for (const int k : keypoints) {
      const int center = candidates[std::size_t(k)];
      std::vector<int> brute;
      for (int p = 0; p < s.cloud.width * s.cloud.height; ++p)
        if (s.cloud.valid[std::size_t(p)] &&
            (s.cloud.points[std::size_t(p)] - s.cloud.points[std::size_t(center)]).norm() <= radius)
          brute.push_back(p);
      EXPECT_EQ(GroupSphere(s.cloud, s.frame.intrinsics, cv::Mat(), center, radius, 1), brute)
          << "radius " << radius;
      // Stride 2: a subset anchored at the center.
      const std::vector<int> coarse =
          GroupSphere(s.cloud, s.frame.intrinsics, cv::Mat(), center, radius, 2);
      EXPECT_NE(std::find(coarse.begin(), coarse.end(), center), coarse.end());
      EXPECT_LT(coarse.size(), brute.size() / 2 + brute.size() / 8 + 2);
    }
  }
}

TEST(LiuSamplingTest, SphereFeaturesAreNormalizedAndHaveNPoints) {
  const Scene s = BoxOnTable();
  const std::vector<int> candidates = KeypointCandidates(s.cloud, cv::Mat(), 3);
  const int center = candidates[candidates.size() / 2];
  const float radius = 0.04f;
  const std::vector<int> pixels =
      GroupSphere(s.cloud, s.frame.intrinsics, cv::Mat(), center, radius, 1);
  ASSERT_GT(pixels.size(), 256u);
  std::vector<float> many, few, few_filled;
  EXPECT_EQ(
      AppendSphereFeatures(s.cloud, s.frame.color_bgr, pixels, center, radius, 256, true, 1, &many),
      256);
  const std::vector<int> some(pixels.begin(), pixels.begin() + 40);
  EXPECT_EQ(
      AppendSphereFeatures(s.cloud, s.frame.color_bgr, some, center, radius, 256, false, 1, &few),
      40);
  EXPECT_EQ(AppendSphereFeatures(s.cloud, s.frame.color_bgr, some, center, radius, 256, true, 1,
                                 &few_filled),
            256);
  ASSERT_EQ(many.size(), 256u * kLiuPointFeatures);
  // FPS starts at the keypoint: the first point is the origin.
  EXPECT_FLOAT_EQ(many[0], 0.0f);
  std::set<std::vector<float>> distinct;
  for (std::size_t i = 0; i < many.size(); i += kLiuPointFeatures) {
    const Eigen::Map<const Eigen::Vector3f> x(&many[i]), rgb(&many[i + 3]), n(&many[i + 6]);
    EXPECT_LE(x.norm(), 1.0f + 1e-5f);
    EXPECT_NEAR(n.norm(), 1.0f, 1e-4f);
    EXPECT_NEAR(rgb.x(), 240.0f / 255, 1e-6f);  // r g b from the B G R image
    EXPECT_NEAR(rgb.z(), 30.0f / 255, 1e-6f);
    distinct.insert(std::vector<float>(&many[i], &many[i] + kLiuPointFeatures));
  }
  EXPECT_EQ(distinct.size(), 256u);  // FPS picks distinct points
  // Filled: the 40 points each at least once, the rest repeats of them.
  std::set<std::vector<float>> own, filled;
  for (std::size_t i = 0; i < few.size(); i += kLiuPointFeatures)
    own.insert(std::vector<float>(&few[i], &few[i] + kLiuPointFeatures));
  for (std::size_t i = 0; i < few_filled.size(); i += kLiuPointFeatures)
    filled.insert(std::vector<float>(&few_filled[i], &few_filled[i] + kLiuPointFeatures));
  EXPECT_EQ(own, filled);
}

TEST(LiuSamplingTest, TurningTheCameraAboutItsAxisTurnsTheFeatures) {
  std::vector<float> f = {0.5f, 0.0f, 0.2f, 0.1f, 0.2f, 0.3f, 0.0f, 1.0f, 0.0f};
  RotateAboutOpticalAxis(f, std::numbers::pi / 2);
  const std::vector<float> expected = {0.0f, 0.5f, 0.2f, 0.1f, 0.2f, 0.3f, -1.0f, 0.0f, 0.0f};
  for (std::size_t i = 0; i < f.size(); ++i) EXPECT_NEAR(f[i], expected[i], 1e-6f) << i;
}

}  // namespace
}  // namespace posebench::recognizer
