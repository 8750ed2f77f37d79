#include "eval/matching.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace posebench::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDiameterM = 0.1;

Pose At(double x_m, double y_m = 0, double z_m = 1.0) {
  return Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x_m, y_m, z_m));
}

GtInstance Gt(int gt_id, const Pose& pose, int obj_id = 1, double visib_fract = 1.0) {
  GtInstance gt;
  gt.scene_id = 1;
  gt.im_id = 7;
  gt.gt_id = gt_id;
  gt.obj_id = obj_id;
  gt.cam_from_model = pose;
  gt.visib_fract = visib_fract;
  return gt;
}

BopResult Est(double score, const Pose& pose, int obj_id = 1, int im_id = 7) {
  BopResult est;
  est.scene_id = 1;
  est.im_id = im_id;
  est.obj_id = obj_id;
  est.score = score;
  est.cam_from_model = pose;
  return est;
}

// A flat model (z = 0 in its frame) so that a pure translation gives known MSSD = |shift| and
// known MSPD = fx |shift| / Z for shifts parallel to the image.
std::vector<Eigen::Vector3d> FlatPoints() {
  std::vector<Eigen::Vector3d> points;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j) points.emplace_back(0.005 * i, 0.005 * j, 0.0);
  return points;
}

std::vector<Eigen::Vector3d> CylinderPoints() {
  std::vector<Eigen::Vector3d> points;
  for (int ring = 0; ring <= 4; ++ring)
    for (int s = 0; s < 36; ++s) {
      const double a = 2 * kPi * s / 36;
      points.emplace_back(0.03 * std::cos(a), 0.03 * std::sin(a), -0.04 + 0.02 * ring);
    }
  return points;
}

struct Fixture {
  std::map<int, BopModelInfo> infos;
  std::map<int, std::vector<Eigen::Vector3d>> points;
  CameraIntrinsics K;
  Fixture() {
    infos[1].diameter_m = kDiameterM;
    points[1] = FlatPoints();
    infos[2].diameter_m = kDiameterM;
    infos[2].symmetries.continuous.push_back({Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()});
    points[2] = CylinderPoints();
  }
  ErrorTable Table(std::span<const GtInstance> gts, std::span<const BopResult> ests,
                   const VsdFunction& vsd = {}, ErrorTableOptions options = {}) const {
    const CameraIntrinsics k = K;
    return ComputeErrorTable(
        gts, ests, infos, points, [k](int, int) { return k; }, vsd, options);
  }
};

// The hand-worked case. gt0 at x = 0, gt1 at x = 6 mm (diameter 10 cm, so MSSD / d = shift / 0.1).
//   estimate A, x = 4 mm: 0.04 to gt0, 0.02 to gt1
//   estimate B, x = 9 mm: 0.09 to gt0, 0.03 to gt1
// Threshold 0.05, A first (higher score): A takes gt1 (its lowest), B finds gt1 taken and gt0 at
// 0.09 >= 0.05: recall 1/2. Threshold 0.1: B takes gt0: recall 1. B first at 0.05: B takes gt1,
// A takes gt0 (0.04): recall 1 - the greedy order by score matters.
TEST(MatchingTest, HandWorkedGreedyMatching) {
  Fixture f;
  const std::vector<GtInstance> gts = {Gt(0, At(0)), Gt(1, At(0.006))};
  const std::vector<BopResult> a_first = {Est(0.9, At(0.004)), Est(0.8, At(0.009))};
  const ErrorTable table = f.Table(gts, a_first);
  ASSERT_EQ(table.pairs.size(), 4u);
  EXPECT_NEAR(NormalizedError(table.pairs[0], ErrorType::kMssd), 0.04, 1e-9);
  EXPECT_NEAR(NormalizedError(table.pairs[1], ErrorType::kMssd), 0.02, 1e-9);

  std::vector<GtMatch> m = MatchPoses(table, ErrorType::kMssd, 0.05);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].est_index, -1);
  EXPECT_EQ(m[1].est_index, 0);  // A -> gt1
  EXPECT_NEAR(m[1].error, 0.02, 1e-9);
  EXPECT_DOUBLE_EQ(Recall(m), 0.5);

  m = MatchPoses(table, ErrorType::kMssd, 0.1);
  EXPECT_EQ(m[0].est_index, 1);  // B -> gt0
  EXPECT_EQ(m[1].est_index, 0);
  EXPECT_DOUBLE_EQ(Recall(m), 1.0);

  const std::vector<BopResult> b_first = {Est(0.5, At(0.004)), Est(0.8, At(0.009))};
  m = MatchPoses(f.Table(gts, b_first), ErrorType::kMssd, 0.05);
  EXPECT_EQ(m[0].est_index, 0);  // A -> gt0
  EXPECT_EQ(m[1].est_index, 1);  // B -> gt1
  EXPECT_DOUBLE_EQ(Recall(m), 1.0);
}

TEST(MatchingTest, ThresholdIsStrict) {
  Fixture f;
  const std::vector<GtInstance> gts = {Gt(0, At(0))};
  // Exactly 0.05 of the diameter (5 mm; translation shift of binary-exact numbers).
  const std::vector<BopResult> ests = {Est(1, At(0.005))};
  const ErrorTable table = f.Table(gts, ests);
  const double error = NormalizedError(table.pairs[0], ErrorType::kMssd);
  EXPECT_EQ(Recall(MatchPoses(table, ErrorType::kMssd, error)), 0.0);
  EXPECT_EQ(Recall(MatchPoses(table, ErrorType::kMssd, std::nextafter(error, 1.0))), 1.0);
}

TEST(MatchingTest, EqualScoresKeepFileOrder) {
  Fixture f;
  const std::vector<GtInstance> gts = {Gt(0, At(0))};
  // Both would match; with equal scores the first in the file takes the instance.
  const std::vector<BopResult> ests = {Est(0.5, At(0.004)), Est(0.5, At(0.001))};
  MatchingOptions all;
  all.n_top = 0;
  const std::vector<GtMatch> m = MatchPoses(f.Table(gts, ests), ErrorType::kMssd, 0.1, 0, all);
  EXPECT_EQ(m[0].est_index, 0);
}

TEST(MatchingTest, InstancesBelowVisibGtMinAreNotCountedAndTopKFollowsValidCount) {
  Fixture f;
  // gt1 is 5% visible: not a target. With n_top -1 only one estimate (the best scored) of the
  // object is evaluated, since one instance is valid.
  const std::vector<GtInstance> gts = {Gt(0, At(0)), Gt(1, At(0.05), 1, 0.05)};
  const std::vector<BopResult> ests = {Est(0.9, At(0.03)), Est(0.8, At(0.001)),
                                       Est(0.7, At(0.0501))};
  const ErrorTable table = f.Table(gts, ests);
  std::vector<GtMatch> m = MatchPoses(table, ErrorType::kMssd, 0.1);
  EXPECT_TRUE(m[0].valid);
  EXPECT_FALSE(m[1].valid);
  EXPECT_EQ(m[0].est_index, -1);  // the top estimate is 0.3 d away; the good one is not evaluated
  EXPECT_EQ(m[1].est_index, -1);  // invalid instances are never matched
  EXPECT_DOUBLE_EQ(Recall(m), 0.0);
  MatchingOptions all;
  all.n_top = 0;
  m = MatchPoses(table, ErrorType::kMssd, 0.1, 0, all);
  EXPECT_EQ(m[0].est_index, 1);
  EXPECT_DOUBLE_EQ(Recall(m), 1.0);  // denominator: the one valid instance
}

TEST(MatchingTest, AverageRecallOverBopThresholdsAndMspdWidthScaling) {
  Fixture f;
  f.K = CameraIntrinsics{1050, 1050, 639.5, 479.5, 1280, 960};
  const std::vector<GtInstance> gts = {Gt(0, At(0))};
  // 22 px at 1280 px width = 11 px at BOP's 640: below 15..50 (8 of 10 thresholds), not 5, 10.
  const double shift_m = 22.0 / 1050.0;
  const std::vector<BopResult> ests = {Est(1, At(shift_m))};
  const ErrorTable table = f.Table(gts, ests);
  EXPECT_NEAR(table.pairs[0].mspd_px, 22.0, 1e-9);
  EXPECT_NEAR(NormalizedError(table.pairs[0], ErrorType::kMspd), 11.0, 1e-9);
  const Bop19Scores scores = ComputeBop19Scores(table);
  EXPECT_DOUBLE_EQ(scores.mspd.average_recall, 0.8);
  // MSSD = 20.95 mm = 0.2095 d: below 0.25..0.50, 6 of 10.
  EXPECT_DOUBLE_EQ(scores.mssd.average_recall, 0.6);
  EXPECT_DOUBLE_EQ(scores.mssd.obj_average_recall.at(1), 0.6);
  EXPECT_FALSE(scores.vsd.has_value());
  EXPECT_DOUBLE_EQ(scores.ar, 0.7);
}

TEST(MatchingTest, VsdAverageRecallIsOverTausAndThresholds) {
  Fixture f;
  const std::vector<GtInstance> gts = {Gt(0, At(0)), Gt(1, At(0.3))};
  const std::vector<BopResult> ests = {Est(0.9, At(0)), Est(0.8, At(0.3)), Est(0.1, At(0.3))};
  int calls = 0;
  // A fake VSD: 0.2 for the first tau, 0.6 (never correct) for the others.
  const VsdFunction vsd = [&calls](const BopResult&, const GtInstance&,
                                   std::span<const double> taus) {
    ++calls;
    std::vector<double> e(taus.size(), 0.6);
    e[0] = 0.2;
    return e;
  };
  const ErrorTable table = f.Table(gts, ests, vsd);
  // Only the two top estimates (two valid instances) are rendered, against both instances.
  EXPECT_EQ(calls, 4);
  const Bop19Scores scores = ComputeBop19Scores(table);
  ASSERT_TRUE(scores.vsd.has_value());
  EXPECT_EQ(scores.vsd->recalls.size(), 100u);
  // Tau 0: recall 1 for thresholds 0.25..0.5 (6 of 10); other taus: 0. Mean: 6 / 100.
  EXPECT_NEAR(scores.vsd->average_recall, 0.06, 1e-12);
  EXPECT_DOUBLE_EQ(scores.mssd.average_recall, 1.0);
  EXPECT_NEAR(scores.ar, (0.06 + 1.0 + 1.0) / 3, 1e-12);
}

TEST(MatchingTest, AddDetectionUsesAddSForSymmetricObjects) {
  Fixture f;
  const Pose quarter_turn(Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ())),
                          Eigen::Vector3d::Zero());
  const std::vector<GtInstance> gts = {
      Gt(0, At(0)),                // obj 1, found
      Gt(1, At(0.3)),              // obj 1, missed: FN
      Gt(2, At(-0.3), 2),          // obj 2 (cylinder), found up to its symmetry
      Gt(3, At(0, 0.3), 1, 0.02),  // obj 1, 2% visible: its match is ignored
  };
  const std::vector<BopResult> ests = {
      Est(0.9, At(0.005)),                   // ADD 0.05 d to gt0: TP
      Est(0.8, At(0.15)),                    // far from everything: FP
      Est(0.7, At(-0.3) * quarter_turn, 2),  // ADD large, ADD-S 0: TP
      Est(0.6, At(0.0, 0.301)),              // matches the 2% visible gt3: ignored
      Est(0.5, At(0, 0, 1), 3),              // an object not in the image: FP
  };
  const ErrorTable table = f.Table(gts, ests);
  const DetectionScores s = ComputeAddDetectionScores(table, 0.1);
  EXPECT_EQ(s.true_positives, 2);
  EXPECT_EQ(s.false_positives, 2);
  EXPECT_EQ(s.false_negatives, 1);
  EXPECT_EQ(s.ignored, 1);
  EXPECT_DOUBLE_EQ(s.precision, 0.5);
  EXPECT_DOUBLE_EQ(s.recall, 2.0 / 3.0);
  EXPECT_NEAR(s.f1, 2 * 0.5 * (2.0 / 3) / (0.5 + 2.0 / 3), 1e-12);
  // Plain ADD would reject the cylinder's estimate.
  std::vector<GtMatch> add = MatchPoses(table, ErrorType::kAdd, 0.1, 0, {.n_top = 0});
  EXPECT_EQ(add[2].est_index, -1);
  std::vector<GtMatch> ad = MatchPoses(table, ErrorType::kAddOrAddS, 0.1, 0, {.n_top = 0});
  EXPECT_EQ(ad[2].est_index, 2);
}

TEST(MatchingTest, GtInstancesOfSceneReadsVisibility) {
  BopScene scene;
  scene.scene_id = 3;
  scene.gt[5] = {BopGroundTruth{1, At(0)}, BopGroundTruth{2, At(0.1)}};
  scene.gt_info[5].resize(2);
  scene.gt_info[5][1].visib_fract = 0.25;
  scene.gt[6] = {BopGroundTruth{4, At(0)}};  // no gt_info for image 6
  const std::vector<GtInstance> gts = GtInstancesOfScene(scene);
  ASSERT_EQ(gts.size(), 3u);
  EXPECT_EQ(gts[1].scene_id, 3);
  EXPECT_EQ(gts[1].im_id, 5);
  EXPECT_EQ(gts[1].gt_id, 1);
  EXPECT_EQ(gts[1].obj_id, 2);
  EXPECT_DOUBLE_EQ(gts[1].visib_fract, 0.25);
  EXPECT_DOUBLE_EQ(gts[2].visib_fract, 1.0);
}

}  // namespace
}  // namespace posebench::eval
