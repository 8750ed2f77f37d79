#include "sim/scene/camera_rig.h"

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/error.h"

namespace posebench::sim {
namespace {

TEST(CameraRigTest, LookAtPutsTheTargetOnTheOpticalAxisWithUpUp) {
  const Eigen::Vector3d target(0.1, -0.2, 0.05);
  for (double elevation : {10.0, 45.0, 80.0})
    for (double azimuth : {0.0, 70.0, 200.0}) {
      const Eigen::Vector3d eye = OrbitEye(target, elevation, azimuth, 0.9);
      EXPECT_NEAR((eye - target).norm(), 0.9, 1e-12);
      EXPECT_NEAR(std::asin((eye - target).z() / 0.9) * 180 / M_PI, elevation, 1e-9);
      const Pose world_from_cam = WorldFromCamLookingAt(eye, target);
      const Eigen::Vector3d target_in_cam = world_from_cam.Inverse() * target;
      EXPECT_NEAR(target_in_cam.x(), 0, 1e-12);
      EXPECT_NEAR(target_in_cam.y(), 0, 1e-12);
      EXPECT_NEAR(target_in_cam.z(), 0.9, 1e-12);
      // A point above the target appears higher in the image (smaller v).
      const CameraIntrinsics k = CameraIntrinsics::KinectV1();
      const Eigen::Vector3d above_in_cam =
          world_from_cam.Inverse() * (target + Eigen::Vector3d(0, 0, 0.05));
      EXPECT_LT(k.Project(above_in_cam).y(), k.cy);
      EXPECT_NEAR(k.Project(above_in_cam).x(), k.cx, 1e-6);  // no roll
    }
  EXPECT_THROW(WorldFromCamLookingAt(target, target), CheckError);
  EXPECT_THROW(WorldFromCamLookingAt(target + Eigen::Vector3d(0, 0, 1), target), CheckError);
}

TEST(CameraRigTest, OrbitIsElevationMajor) {
  const auto cams = OrbitCameras(Eigen::Vector3d::Zero(), {30, 60}, {0, 90, 180}, 1.0);
  ASSERT_EQ(cams.size(), 6u);
  EXPECT_NEAR(cams[1].translation().y(), std::cos(M_PI / 6), 1e-12);  // elevation 30, azimuth 90
  EXPECT_NEAR(cams[3].translation().z(), std::sin(M_PI / 3), 1e-12);  // elevation 60, azimuth 0
}

TEST(CameraRigTest, TrajectoryPassesThroughWaypointsAndIsSmooth) {
  std::vector<Waypoint> waypoints;
  for (int i = 0; i < 4; ++i)
    waypoints.push_back(
        {OrbitEye(Eigen::Vector3d::Zero(), 40, 30.0 * i, 0.8), Eigen::Vector3d::Zero()});
  const auto poses = SampleTrajectory(waypoints, 30, 3);  // 91 frames, waypoints at 0, 30, 60, 90
  ASSERT_EQ(poses.size(), 91u);
  for (int i = 0; i < 4; ++i)
    EXPECT_LT((poses[30 * i].translation() - waypoints[i].eye_in_world).norm(), 1e-12) << i;
  // Smooth: consecutive steps differ little relative to the mean step (no kinks at waypoints).
  double path_m = 0;
  for (size_t f = 1; f < poses.size(); ++f)
    path_m += (poses[f].translation() - poses[f - 1].translation()).norm();
  const double mean_step_m = path_m / (poses.size() - 1);
  double max_step_change = 0;
  for (size_t f = 2; f < poses.size(); ++f) {
    const Eigen::Vector3d a = poses[f - 1].translation() - poses[f - 2].translation();
    const Eigen::Vector3d b = poses[f].translation() - poses[f - 1].translation();
    max_step_change = std::max(max_step_change, (b - a).norm() / mean_step_m);
  }
  EXPECT_LT(max_step_change, 0.1);
  // The path follows the orbit arc: every eye stays near 0.8 m from the target.
  for (const Pose& p : poses) EXPECT_NEAR(p.translation().norm(), 0.8, 0.01);
}

}  // namespace
}  // namespace posebench::sim
