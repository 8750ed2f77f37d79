#include "recognizer/mog/modes.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>

#include "core/error.h"
#include "core/random.h"
#include "core/util.h"
#include "recognizer/mog/mog_test_util.h"
#include "tests/support/test_support.h"

namespace posebench::recognizer {
namespace {

using test_util::KeypointCovariance;
using test_util::SampleNormal;

using testing::PosesNear;
using testing::TestRng;

constexpr MixtureKind kKinds[] = {MixtureKind::kMog6d, MixtureKind::kMopg};

// `count` components jittered around `truth` (jitter 3 mm / 2 deg, each 5 mm / 3 deg wide).
void AddBlob(MixtureKind kind, std::mt19937_64& rng, const Pose& truth, int count,
             std::vector<PoseGaussian>* mixture) {
  const Matrix6d jitter = KeypointCovariance(0.003, 2 * kDegToRad);
  const Matrix6d width = KeypointCovariance(0.005, 3 * kDegToRad);
  for (int i = 0; i < count; ++i) {
    mixture->push_back(ObservationGaussian(kind, truth * Pose::Exp(SampleNormal(rng, jitter)),
                                           width, UniformIn(rng, 0.5, 1.5)));
  }
}

const std::vector<Pose>& ThreeTruths() {
  static const std::vector<Pose> truths = {
      Pose(So3Exp(Eigen::Vector3d(0.3, -0.2, 0.1)), Eigen::Vector3d(0.40, 0.10, 0.80)),
      Pose(So3Exp(Eigen::Vector3d(-1.2, 0.4, 0.9)), Eigen::Vector3d(0.10, -0.20, 0.60)),
      Pose(So3Exp(Eigen::Vector3d(0.0, 2.2, -0.5)), Eigen::Vector3d(-0.30, 0.05, 0.90))};
  return truths;
}

TEST(FindModesTest, FindsThreeSeparatedPosesSortedByDensity) {
  for (MixtureKind kind : kKinds) {
    std::mt19937_64 rng = TestRng(1);
    std::vector<PoseGaussian> mixture;
    const int counts[] = {300, 200, 100};  // so the density order is known
    for (int k = 0; k < 3; ++k) AddBlob(kind, rng, ThreeTruths()[k], counts[k], &mixture);
    const std::vector<Mode> modes = FindModes(kind, mixture, ModeOptions());
    ASSERT_EQ(modes.size(), 3u) << MixtureKindName(kind);
    for (int k = 0; k < 3; ++k) {
      // The blob's mode is its jitter mean: ~3 mm / sqrt(100) from the truth, plus the skew of a
      // finite sample; 1.5 mm / 0.75 deg is ~5 standard errors.
      EXPECT_TRUE(PosesNear(modes[k].pose, ThreeTruths()[k], 0.75 * kDegToRad, 0.0015))
          << MixtureKindName(kind) << " mode " << k;
      EXPECT_TRUE(modes[k].converged) << MixtureKindName(kind) << " mode " << k << " after "
                                      << modes[k].iterations << " iterations";
      if (k > 0) {
        EXPECT_GT(modes[k - 1].density, modes[k].density);
      }
    }
  }
}

TEST(FindModesTest, OneBlobHasOneMode) {
  for (MixtureKind kind : kKinds) {
    std::mt19937_64 rng = TestRng(2);
    std::vector<PoseGaussian> mixture;
    AddBlob(kind, rng, ThreeTruths()[1], 300, &mixture);
    const std::vector<Mode> modes = FindModes(kind, mixture, ModeOptions());
    ASSERT_EQ(modes.size(), 1u) << MixtureKindName(kind);
    EXPECT_TRUE(PosesNear(modes[0].pose, ThreeTruths()[1], 0.75 * kDegToRad, 0.0015));
  }
}

TEST(FindModesTest, SingleGaussianGivesItsMeanPeakAndCovariance) {
  std::mt19937_64 rng = TestRng(3);
  for (MixtureKind kind : kKinds) {
    const PoseGaussian g =
        ObservationGaussian(kind, Pose::Random(rng, 0.5), KeypointCovariance(0.004, 0.05), 7);
    const std::vector<Mode> modes = FindModes(kind, std::span(&g, 1), ModeOptions());
    ASSERT_EQ(modes.size(), 1u);
    EXPECT_TRUE(PosesNear(modes[0].pose, g.mean, 1e-9, 1e-9));
    EXPECT_NEAR(modes[0].density, 7 * GaussianDensity(kind, g, g.mean), 1e-9 * modes[0].density);
    // H = -p S^-1 for one Gaussian, so -p H^-1 is S itself.
    EXPECT_LT((modes[0].covariance - g.covariance).norm(), 1e-8 * g.covariance.norm());
  }
}

TEST(FindModesTest, CloseEqualPairIsUnimodalAndSeparateRotationsAreTwoModes) {
  for (MixtureKind kind : kKinds) {
    // Two equal Gaussians 1 sigma apart: one mode, at the midpoint.
    PoseGaussian a;
    a.mean = Pose(So3Exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(0.2, 0.3, 0.5));
    a.covariance = KeypointCovariance(0.005, 0.05);
    PoseGaussian b = a;
    b.mean = Retract(kind, a.mean, (Vector6d() << 0.005, 0, 0, 0, 0, 0).finished());
    const PoseGaussian pair[] = {a, b};
    const std::vector<Mode> one = FindModes(kind, pair, ModeOptions());
    ASSERT_EQ(one.size(), 1u);
    EXPECT_TRUE(PosesNear(one[0].pose,
                          Retract(kind, a.mean, (Vector6d() << 0.0025, 0, 0, 0, 0, 0).finished()),
                          1e-6, 1e-6));
    // The same position, rotations 60 deg apart: two modes (the translation test alone would
    // call them duplicates).
    PoseGaussian c = a;
    c.mean = Pose(a.mean.rotation() * So3Exp(Eigen::Vector3d(0, 0, std::numbers::pi / 3)),
                  a.mean.translation());
    const PoseGaussian turned[] = {a, c};
    EXPECT_EQ(FindModes(kind, turned, ModeOptions()).size(), 2u);
  }
}

TEST(FindModesTest, SameInputGivesIdenticalModes) {
  std::mt19937_64 rng = TestRng(4);
  std::vector<PoseGaussian> mixture;
  for (int k = 0; k < 3; ++k) AddBlob(MixtureKind::kMopg, rng, ThreeTruths()[k], 50, &mixture);
  const std::vector<Mode> first = FindModes(MixtureKind::kMopg, mixture, ModeOptions());
  const std::vector<Mode> second = FindModes(MixtureKind::kMopg, mixture, ModeOptions());
  ASSERT_EQ(first.size(), second.size());
  for (size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].pose.ToMatrix(), second[i].pose.ToMatrix());
    EXPECT_EQ(first[i].density, second[i].density);
  }
}

TEST(FindModesTest, TwentyThousandComponentsWithClutter) {
  // Sparse: 6000 votes in three blobs among 14000 clutter votes. Dense: all 20000 in the blobs,
  // so every step of every start sums thousands of neighbours (the worst case of the grid).
  struct Case {
    MixtureKind kind;
    const char* name;
    int counts[3];
  };
  for (const Case& c : {Case{MixtureKind::kMog6d, "sparse", {2400, 1800, 1200}},
                        Case{MixtureKind::kMopg, "sparse", {2400, 1800, 1200}},
                        Case{MixtureKind::kMog6d, "dense", {8000, 7000, 5000}},
                        Case{MixtureKind::kMopg, "dense", {8000, 7000, 5000}}}) {
    const MixtureKind kind = c.kind;
    std::mt19937_64 rng = TestRng(5);
    std::vector<PoseGaussian> mixture;
    for (int k = 0; k < 3; ++k) AddBlob(kind, rng, ThreeTruths()[k], c.counts[k], &mixture);
    // Clutter: wrong votes spread over a 1 m cube with random rotations.
    while (mixture.size() < 20000) {
      Pose p = Pose::Random(rng, 0.5);
      p = Pose(p.rotation(), p.translation() + Eigen::Vector3d(0, 0, 0.7));
      mixture.push_back(ObservationGaussian(kind, p, KeypointCovariance(0.005, 3 * kDegToRad),
                                            UniformIn(rng, 0.5, 1.5)));
    }
    const auto start = std::chrono::steady_clock::now();
    const std::vector<Mode> modes = FindModes(kind, mixture, ModeOptions());
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("[ %s, %s ] FindModes on %zu components: %.3f s, %zu modes\n",
                std::string(MixtureKindName(kind)).c_str(), c.name, mixture.size(), seconds,
                modes.size());
    ASSERT_GE(modes.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      EXPECT_TRUE(PosesNear(modes[k].pose, ThreeTruths()[k], 0.75 * kDegToRad, 0.0015))
          << MixtureKindName(kind) << " mode " << k;
    }
    // Clutter peaks are single votes: far below the blobs.
    if (modes.size() > 3) {
      EXPECT_LT(modes[3].density, 0.1 * modes[2].density);
    }
  }
}

TEST(ModeOptionsTest, CheckRejectsBadValues) {
  EXPECT_NO_THROW(ModeOptions().Check());
  const auto expect_rejected = [](auto mutate, const char* field) {
    test_util::ExpectCheckRejects<ModeOptions>(mutate, field);
  };
  expect_rejected([](ModeOptions& o) { o.max_starts = 0; }, "max_starts");
  expect_rejected([](ModeOptions& o) { o.max_iterations = 0; }, "max_iterations");
  expect_rejected([](ModeOptions& o) { o.tolerance = 0; }, "tolerance");
  expect_rejected([](ModeOptions& o) { o.neighbourhood_m = -1; }, "neighbourhood_m");
  expect_rejected([](ModeOptions& o) { o.merge_translation_m = -1; }, "merge_translation_m");
  expect_rejected([](ModeOptions& o) { o.merge_rotation_deg = std::nan(""); },
                  "merge_rotation_deg");
  EXPECT_THROW(FindModes(MixtureKind::kMopg, {},
                         [] {
                           ModeOptions o;
                           o.max_starts = 0;
                           return o;
                         }()),
               InputError);
}

}  // namespace
}  // namespace posebench::recognizer
