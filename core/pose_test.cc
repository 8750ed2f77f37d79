#include "core/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

constexpr int kSamples = 2000;

Vector6d RandomTangent(std::mt19937_64& rng, double max_angle_rad) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector6d xi;
  for (int i = 0; i < 3; ++i) xi[i] = 2.0 * u(rng);
  Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  axis.normalize();
  xi.tail<3>() = axis * (0.5 * (u(rng) + 1.0) * max_angle_rad);
  return xi;
}

TEST(PoseTest, LogOfExpIsIdentityOnManySamples) {
  auto rng = testing::TestRng(1);
  for (int i = 0; i < kSamples; ++i) {
    // Angles below pi: Log returns the angle in [0, pi], so beyond that the vector wraps.
    const Vector6d xi = RandomTangent(rng, M_PI - 1e-3);
    const Vector6d back = Pose::Exp(xi).Log();
    ASSERT_LT((back - xi).norm(), 1e-9 * (1 + xi.norm())) << "xi = " << xi.transpose();
  }
}

TEST(PoseTest, SmallAnglesUseTheSeriesWithoutLosingPrecision) {
  for (double angle : {0.0, 1e-12, 1e-8, 1e-5, 1e-4, 9e-4, 1.1e-3, 1e-2}) {
    Vector6d xi;
    xi << 0.3, -0.2, 0.1, angle, -angle * 0.5, angle * 0.25;
    EXPECT_LT((Pose::Exp(xi).Log() - xi).norm(), 1e-12) << "angle " << angle;
  }
}

TEST(PoseTest, ExpOfLogIsIdentity) {
  auto rng = testing::TestRng(2);
  for (int i = 0; i < kSamples; ++i) {
    const Pose t = Pose::Random(rng, 5.0);
    ASSERT_TRUE(testing::PosesNear(Pose::Exp(t.Log()), t, 1e-9, 1e-9));
  }
}

TEST(PoseTest, InverseAndAssociativity) {
  auto rng = testing::TestRng(3);
  for (int i = 0; i < kSamples; ++i) {
    const Pose a = Pose::Random(rng, 3.0), b = Pose::Random(rng, 3.0), c = Pose::Random(rng, 3.0);
    ASSERT_TRUE(testing::PosesNear(a * a.Inverse(), Pose::Identity(), 1e-12, 1e-12));
    ASSERT_TRUE(testing::PosesNear(a.Inverse() * a, Pose::Identity(), 1e-12, 1e-12));
    ASSERT_TRUE(testing::PosesNear((a * b) * c, a * (b * c), 1e-12, 1e-12));
    ASSERT_TRUE(testing::PosesNear((a * b).Inverse(), b.Inverse() * a.Inverse(), 1e-12, 1e-12));
  }
}

TEST(PoseTest, AdjointIdentity) {
  // Exp(Ad(T) x) = T Exp(x) T^-1.
  auto rng = testing::TestRng(4);
  for (int i = 0; i < kSamples; ++i) {
    const Pose t = Pose::Random(rng, 3.0);
    const Vector6d x = RandomTangent(rng, 2.0);
    const Pose lhs = Pose::Exp(t.Adjoint() * x);
    const Pose rhs = t * Pose::Exp(x) * t.Inverse();
    ASSERT_TRUE(testing::PosesNear(lhs, rhs, 1e-9, 1e-9));
  }
}

TEST(PoseTest, ActionOnPointsMatchesMatrix) {
  auto rng = testing::TestRng(5);
  for (int i = 0; i < 200; ++i) {
    const Pose b_from_a = Pose::Random(rng, 2.0);
    const Eigen::Vector3d x_in_a = Eigen::Vector3d::Random();
    const Eigen::Vector4d h = b_from_a.ToMatrix() * x_in_a.homogeneous();
    EXPECT_LT((b_from_a * x_in_a - h.head<3>()).norm(), 1e-12);
    EXPECT_LT((b_from_a.Inverse() * (b_from_a * x_in_a) - x_in_a).norm(), 1e-12);
  }
}

TEST(PoseTest, ConversionsRoundTrip) {
  auto rng = testing::TestRng(6);
  for (int i = 0; i < 200; ++i) {
    const Pose t = Pose::Random(rng, 2.0);
    EXPECT_TRUE(testing::PosesNear(Pose::FromMatrix(t.ToMatrix()), t, 1e-12, 1e-12));
    EXPECT_TRUE(testing::PosesNear(Pose(t.RotationMatrix(), t.translation()), t, 1e-12, 1e-12));
    EXPECT_TRUE(testing::PosesNear(Pose(t.rotation(), t.translation()), t, 1e-12, 1e-12));
  }
  Eigen::Matrix3d not_rotation = Eigen::Matrix3d::Identity();
  not_rotation(0, 0) = -1;  // a reflection
  EXPECT_THROW(Pose(not_rotation, Eigen::Vector3d::Zero()), CheckError);
  Eigen::Matrix4d bad = Eigen::Matrix4d::Identity();
  bad(3, 0) = 1;
  EXPECT_THROW(Pose::FromMatrix(bad), CheckError);
}

TEST(PoseTest, ExpOfPureTranslationAndPureRotation) {
  Vector6d xi = Vector6d::Zero();
  xi.head<3>() << 1, 2, 3;
  EXPECT_LT((Pose::Exp(xi).translation() - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
  xi.setZero();
  xi[5] = M_PI / 2;  // 90 degrees about z maps x to y
  EXPECT_LT((Pose::Exp(xi) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

TEST(PoseTest, InterpolationEndsAndMidpoint) {
  auto rng = testing::TestRng(7);
  for (int i = 0; i < 200; ++i) {
    const Pose a = Pose::Random(rng, 2.0), b = Pose::Random(rng, 2.0);
    EXPECT_TRUE(testing::PosesNear(Pose::Interpolate(a, b, 0.0), a, 1e-9, 1e-12));
    EXPECT_TRUE(testing::PosesNear(Pose::Interpolate(a, b, 1.0), b, 1e-9, 1e-12));
    const Pose mid = Pose::Interpolate(a, b, 0.5);
    EXPECT_NEAR(a.RotationAngleTo(mid), mid.RotationAngleTo(b), 1e-9);
    EXPECT_NEAR(a.RotationAngleTo(mid), 0.5 * a.RotationAngleTo(b), 1e-9);
    EXPECT_LT((mid.translation() - 0.5 * (a.translation() + b.translation())).norm(), 1e-12);
  }
}

TEST(PoseTest, RandomRotationsAreUniform) {
  // For uniform rotations the image of a fixed axis is uniform on the sphere: mean ~ 0 and
  // the share in the upper hemisphere ~ 1/2.
  auto rng = testing::TestRng(8);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int upper = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d z = Pose::Random(rng, 0.0).rotation() * Eigen::Vector3d::UnitZ();
    sum += z;
    upper += z.z() > 0;
  }
  EXPECT_LT((sum / n).norm(), 0.03);
  EXPECT_NEAR(upper / double(n), 0.5, 0.02);
}

TEST(PoseTest, PlausiblePosesAreFiniteAndWithinTheBound) {
  EXPECT_TRUE(IsPlausiblePose(Pose()));
  EXPECT_TRUE(IsPlausiblePose(Pose(So3Exp({0.1, 2, 3}), {0, 0, kMaxPlausibleDistanceM})));
  EXPECT_EQ(ImplausiblePositionReason({3e4, -4e4, 5e4}), "");
  // Beyond the bound, measured as a distance (each coordinate alone is within it).
  EXPECT_EQ(ImplausiblePositionReason({8e4, 8e4, 0}),
            "lies 113137 m from the origin, beyond the plausible 100000 m");
  // Far beyond: the distance is still finite (a plain norm would overflow to inf).
  EXPECT_EQ(ImplausiblePositionReason({1e308, 1e308, 0}),
            "lies 1.41421e+308 m from the origin, beyond the plausible 100000 m");
  EXPECT_EQ(ImplausiblePositionReason({0, std::nan(""), 0}), "is not finite");
  EXPECT_EQ(ImplausiblePoseReason(Pose(Eigen::Quaterniond::Identity(), {1e19, 0, 0})),
            "its translation lies 1e+19 m from the origin, beyond the plausible 100000 m");
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ImplausiblePoseReason(Pose(Eigen::Quaterniond::Identity(), {0, inf, 0})),
            "its translation is not finite");
  EXPECT_EQ(ImplausiblePoseReason(Pose(So3Exp({inf, 0, 0}), {0, 0, 1})),
            "its rotation is not finite");
  EXPECT_FALSE(IsPlausiblePose(Pose(So3Exp({inf, 0, 0}), {0, 0, 1})));
}

}  // namespace
}  // namespace posebench
