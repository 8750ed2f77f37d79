#include "eval/pose_error.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace posebench::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

Pose Translation(double x, double y, double z) {
  return Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, y, z));
}
Pose RotationZ(double angle_rad, const Eigen::Vector3d& t = Eigen::Vector3d::Zero()) {
  return Pose(Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ())), t);
}

// Points of a closed cylinder (radius r, height h, axis z through the origin), sampled with
// `sectors` equal angular steps so that rotations by 2 pi / sectors map the set onto itself.
std::vector<Eigen::Vector3d> CylinderPoints(double radius_m, double height_m, int sectors,
                                            int rings) {
  std::vector<Eigen::Vector3d> points;
  for (int ring = 0; ring <= rings; ++ring) {
    const double z = -height_m / 2 + height_m * ring / rings;
    for (int s = 0; s < sectors; ++s) {
      const double a = 2 * kPi * s / sectors;
      points.emplace_back(radius_m * std::cos(a), radius_m * std::sin(a), z);
    }
  }
  return points;
}

std::vector<Eigen::Vector3d> RandomPoints(int count, double half_size_m, std::uint64_t salt) {
  std::mt19937_64 rng = ::posebench::testing::TestRng(salt);
  std::uniform_real_distribution<double> u(-half_size_m, half_size_m);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  return points;
}

TEST(PoseErrorTest, RotationAndTranslationErrors) {
  const Pose gt = RotationZ(0.3, {0.1, 0.2, 0.8});
  const Pose est = gt * RotationZ(10 * kPi / 180) * Translation(0, 0, 0);
  EXPECT_NEAR(RotationErrorDeg(est, gt), 10.0, 1e-9);
  EXPECT_NEAR(RotationErrorDeg(gt, gt), 0.0, 1e-9);
  EXPECT_NEAR(TranslationErrorM(Translation(0.1, 0.2, 0.83), gt), 0.03, 1e-12);
}

TEST(PoseErrorTest, AddOfAOneCentimeterOffsetIsOneCentimeter) {
  const auto points = RandomPoints(500, 0.05, 1);
  const Pose gt = RotationZ(0.7, {0.0, 0.1, 0.6});
  const Pose est = Translation(0.01, 0, 0) * gt;  // 1 cm along the camera's x
  EXPECT_NEAR(Add(est, gt, points), 0.01, 1e-12);
  EXPECT_NEAR(Add(gt, gt, points), 0.0, 1e-15);
}

TEST(PoseErrorTest, AddSIsZeroForARotatedSymmetricObjectWhileAddIsLarge) {
  const auto points = CylinderPoints(0.04, 0.1, 36, 10);
  const Pose gt = RotationZ(0.2, {0.05, -0.02, 0.7});
  const Pose est = gt * RotationZ(2 * kPi * 9 / 36);  // a quarter turn about the axis
  EXPECT_LT(AddS(est, gt, points), 1e-9);
  // ADD: every point moved along a chord of a quarter turn, r sqrt(2) = 5.66 cm.
  EXPECT_NEAR(Add(est, gt, points), 0.04 * std::sqrt(2.0), 1e-9);
}

TEST(PoseErrorTest, AddSEqualsBruteForceNearestNeighbours) {
  const auto points = RandomPoints(800, 0.1, 2);
  std::mt19937_64 rng = ::posebench::testing::TestRng(3);
  for (int trial = 0; trial < 5; ++trial) {
    const Pose gt = Pose::Random(rng, 0.5);
    const Pose est = gt * Pose::Exp((Vector6d() << 0.01, 0, -0.02, 0.1, 0.2, -0.1).finished());
    double sum = 0;
    for (const auto& p : points) {
      double best = 1e300;
      for (const auto& q : points) best = std::min(best, (gt * p - est * q).norm());
      sum += best;
    }
    EXPECT_NEAR(AddS(est, gt, points), sum / points.size(), 1e-12);
    EXPECT_LE(AddS(est, gt, points), Add(est, gt, points) + 1e-15);
  }
}

TEST(PoseErrorTest, ContinuousSymmetryHas315StepsForTheBopDefault) {
  BopModelInfo info;
  info.diameter_m = 0.2;
  info.symmetries.continuous.push_back({Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()});
  // bop_toolkit: ceil(pi / max_sym_disc_step); the diameter cancels out.
  EXPECT_EQ(SymmetryTransformations(info).size(), 315u);
  EXPECT_EQ(SymmetryTransformations(info, 0.1).size(), 32u);
  info.diameter_m = 2.0;
  EXPECT_EQ(SymmetryTransformations(info).size(), 315u);
  const std::vector<Pose> syms = SymmetryTransformations(info);
  EXPECT_TRUE(::posebench::testing::PosesNear(syms[0], Pose::Identity(), 1e-12, 1e-12));
  EXPECT_NEAR(syms[1].RotationAngleTo(Pose::Identity()), 2 * kPi / 315, 1e-12);
  // Every rotation is about z: z stays put.
  for (const Pose& s : syms)
    EXPECT_TRUE((s * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitZ()));
}

TEST(PoseErrorTest, SymmetryTransformationsCombineDiscreteAndContinuous) {
  BopModelInfo info;
  info.symmetries.discrete.push_back(
      Pose(Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX())),
           Eigen::Vector3d::Zero()));
  EXPECT_EQ(SymmetryTransformations(info).size(), 2u);  // identity + the flip
  // An axis through an offset point: that point is fixed by every transformation.
  const Eigen::Vector3d offset(0.01, 0.02, 0);
  info.symmetries.continuous.push_back({Eigen::Vector3d::UnitZ(), offset});
  const std::vector<Pose> syms = SymmetryTransformations(info, 0.1);
  ASSERT_EQ(syms.size(), 2u * 32u);
  for (int i = 0; i < 32; ++i) EXPECT_TRUE((syms[i] * offset).isApprox(offset, 1e-12));
}

TEST(PoseErrorTest, MssdWithADiscreteSymmetryIsZeroForTheSymmetricPose) {
  // A box with a 180-degree symmetry about z.
  std::vector<Eigen::Vector3d> points;
  for (double x : {-0.05, 0.05})
    for (double y : {-0.03, 0.03})
      for (double z : {-0.02, 0.02}) points.emplace_back(x, y, z);
  BopModelInfo info;
  info.symmetries.discrete.push_back(RotationZ(kPi));
  const std::vector<Pose> syms = SymmetryTransformations(info);
  const Pose gt = RotationZ(0.4, {0.02, 0.01, 0.5});
  const Pose flipped = gt * RotationZ(kPi);
  EXPECT_LT(Mssd(flipped, gt, points, syms), 1e-12);
  const std::vector<Pose> identity_only = {Pose::Identity()};
  // Without the symmetry: the farthest corner moves across the box's diagonal in x-y.
  EXPECT_NEAR(Mssd(flipped, gt, points, identity_only), 2 * std::hypot(0.05, 0.03), 1e-12);
  // A 1 cm shift: MSSD = 1 cm, whatever the symmetry.
  EXPECT_NEAR(Mssd(Translation(0, 0.01, 0) * flipped, gt, points, syms), 0.01, 1e-12);
}

TEST(PoseErrorTest, MspdOfAKnownPixelShift) {
  CameraIntrinsics K;  // fx = fy = 525, 640 x 480
  const auto points = RandomPoints(200, 0.03, 4);
  const Pose gt = RotationZ(0.1, {0, 0, 1.0});
  // A shift of dx at depth Z moves a point by fx dx / Z pixels; a plane of points at Z = 1 m...
  // with depth variation the shift varies, so use a shift parallel to the image at the points'
  // own depth: points all at z = 0 in the model, so all at Z = 1 m.
  std::vector<Eigen::Vector3d> flat;
  for (const auto& p : points) flat.emplace_back(p.x(), p.y(), 0.0);
  const Pose est = Translation(0.004, -0.003, 0) * gt;  // 5 mm at 1 m = 525 * 0.005 px
  const std::vector<Pose> identity_only = {Pose::Identity()};
  EXPECT_NEAR(Mspd(est, gt, flat, identity_only, K), 525.0 * 0.005, 1e-9);
  EXPECT_NEAR(Mspd(gt, gt, flat, identity_only, K), 0.0, 1e-12);
}

// A results CSV may hold any finite number: an estimate 1e305 m off has finite errors (no square
// overflows to infinity), so it is still associated and its distance reported.
TEST(PoseErrorTest, ErrorsOfAFarAwayEstimateAreFinite) {
  CameraIntrinsics K;
  const auto points = RandomPoints(300, 0.03, 5);
  const Pose gt = RotationZ(0.3, {0, 0, 1.0});
  const Pose far = Translation(1e305, -1e305, 1e305) * gt;
  const double expected = std::sqrt(3.0) * 1e305;
  const std::vector<Pose> identity_only = {Pose::Identity()};
  EXPECT_NEAR(TranslationErrorM(far, gt) / expected, 1.0, 1e-12);
  EXPECT_NEAR(Add(far, gt, points) / expected, 1.0, 1e-12);
  EXPECT_NEAR(AddS(far, gt, points) / expected, 1.0, 1e-12);
  EXPECT_NEAR(Mssd(far, gt, points, identity_only) / expected, 1.0, 1e-12);
  const double mspd = Mspd(far, gt, points, identity_only, K);
  EXPECT_TRUE(std::isfinite(mspd)) << mspd;
  EXPECT_GT(mspd, 500.0);  // the estimate projects near the principal point's ray at 45 deg
}

// A model point in the camera's plane projects to NaN (0 / 0) or infinity: bop_toolkit's MSPD is
// then NaN or inf, never correct; std::max used to drop the NaN and call the estimate perfect.
TEST(PoseErrorTest, MspdOfAPointInTheCameraPlaneIsInfinite) {
  CameraIntrinsics K;
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {0, 0, 1}};
  const Pose at_camera;                  // the first point at the camera center: 0 / 0
  const Pose gt = Translation(0, 0, 1);  // both points on the optical axis: the principal point
  const std::vector<Pose> identity_only = {Pose::Identity()};
  EXPECT_EQ(Mspd(at_camera, gt, points, identity_only, K), std::numeric_limits<double>::infinity());
}

// VSD: depth maps of a fronto-parallel square patch.
cv::Mat PatchDepth(const CameraIntrinsics& K, cv::Rect rect, float depth_m) {
  cv::Mat depth(K.height_px, K.width_px, CV_32F, cv::Scalar(0));
  depth(rect).setTo(depth_m);
  return depth;
}

TEST(PoseErrorTest, VsdOfIdenticalDepthMapsIsZeroForEveryTau) {
  CameraIntrinsics K;
  const cv::Mat object = PatchDepth(K, {100, 100, 50, 40}, 0.8f);
  cv::Mat scene = PatchDepth(K, {0, 0, 640, 480}, 1.5f);
  object.copyTo(scene, object > 0);
  const std::vector<double> taus = BopVsdTaus();
  ASSERT_EQ(taus.size(), 10u);
  for (double e : VsdNormalized(object, object, scene, K, kBopVsdDeltaM, 0.1, taus))
    EXPECT_EQ(e, 0.0);
}

TEST(PoseErrorTest, VsdOfDisjointDepthMapsIsOne) {
  CameraIntrinsics K;
  const cv::Mat gt = PatchDepth(K, {100, 100, 50, 40}, 0.8f);
  const cv::Mat est = PatchDepth(K, {300, 200, 50, 40}, 0.8f);
  cv::Mat scene(K.height_px, K.width_px, CV_32F, cv::Scalar(0));  // no depth: all visible
  for (double e : VsdNormalized(est, gt, scene, K, kBopVsdDeltaM, 0.1, BopVsdTaus()))
    EXPECT_EQ(e, 1.0);
}

TEST(PoseErrorTest, VsdOfADepthOffsetCountsPixelsBeyondTau) {
  CameraIntrinsics K;
  // Half the patch 1 cm behind: with no scene depth both are visible; on the optical axis the
  // distance difference is 1 cm, so taus below 1 cm count those pixels, taus above do not.
  const cv::Rect rect(310, 230, 20, 20);
  const cv::Mat gt = PatchDepth(K, rect, 1.0f);
  cv::Mat est = gt.clone();
  est(cv::Rect(310, 230, 10, 20)).setTo(1.01f);
  const cv::Mat scene(K.height_px, K.width_px, CV_32F, cv::Scalar(0));
  const std::vector<double> taus_m = {0.005, 0.02};
  const std::vector<double> e = Vsd(est, gt, scene, K, kBopVsdDeltaM, taus_m);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_DOUBLE_EQ(e[0], 0.5);
  EXPECT_DOUBLE_EQ(e[1], 0.0);
  // Normalised by a 0.1 m diameter the same difference is 0.1 of it.
  const std::vector<double> taus_fraction = {0.05, 0.2};
  const std::vector<double> n = VsdNormalized(est, gt, scene, K, kBopVsdDeltaM, 0.1, taus_fraction);
  EXPECT_DOUBLE_EQ(n[0], 0.5);
  EXPECT_DOUBLE_EQ(n[1], 0.0);
}

TEST(PoseErrorTest, VsdEstimateHiddenBehindAnOccluderIsNotPenalised) {
  CameraIntrinsics K;
  // An occluder at 0.5 m covers the right half of where both poses put the object (1 m). At the
  // true pose that half is invisible; an estimate 5 cm behind there is hidden too.
  const cv::Rect rect(300, 200, 40, 40);
  const cv::Mat gt = PatchDepth(K, rect, 1.0f);
  cv::Mat est = gt.clone();
  est(cv::Rect(320, 200, 20, 40)).setTo(1.05f);
  cv::Mat scene = PatchDepth(K, {0, 0, 640, 480}, 2.0f);
  gt.copyTo(scene, gt > 0);
  scene(cv::Rect(320, 200, 20, 40)).setTo(0.5f);
  const std::vector<double> taus = {0.01};
  EXPECT_EQ(Vsd(est, gt, scene, K, kBopVsdDeltaM, taus)[0], 0.0);
}

TEST(PoseErrorTest, BopThresholds) {
  const std::vector<double> mspd = BopMspdThresholdsPx();
  ASSERT_EQ(mspd.size(), 10u);
  EXPECT_EQ(mspd.front(), 5.0);
  EXPECT_EQ(mspd.back(), 50.0);
  const std::vector<double> mssd = BopMssdThresholds();
  ASSERT_EQ(mssd.size(), 10u);
  EXPECT_NEAR(mssd.front(), 0.05, 1e-15);
  EXPECT_NEAR(mssd.back(), 0.5, 1e-15);
}

}  // namespace
}  // namespace posebench::eval
