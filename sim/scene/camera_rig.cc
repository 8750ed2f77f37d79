#include "sim/scene/camera_rig.h"

#include <cmath>

#include "core/error.h"
#include "core/util.h"

namespace posebench::sim {
namespace {

// Centripetal-free uniform Catmull-Rom between p1 and p2 at s in [0, 1].
Eigen::Vector3d CatmullRom(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                           const Eigen::Vector3d& p2, const Eigen::Vector3d& p3, double s) {
  const double s2 = s * s, s3 = s2 * s;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * s + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * s2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * s3);
}

}  // namespace

Pose WorldFromCamLookingAt(const Eigen::Vector3d& eye_in_world,
                           const Eigen::Vector3d& target_in_world,
                           const Eigen::Vector3d& up_in_world) {
  const Eigen::Vector3d forward = target_in_world - eye_in_world;
  POSEBENCH_CHECK(forward.norm() > 1e-9) << "camera eye is on its target";
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d right = z.cross(up_in_world);
  POSEBENCH_CHECK(right.norm() > 1e-9) << "optical axis parallel to the up direction";
  const Eigen::Vector3d x = right.normalized();
  const Eigen::Vector3d y = z.cross(x);  // image down
  Eigen::Matrix3d world_from_cam_rotation;
  world_from_cam_rotation << x, y, z;
  return Pose(world_from_cam_rotation, eye_in_world);
}

Eigen::Vector3d OrbitEye(const Eigen::Vector3d& target_in_world, double elevation_deg,
                         double azimuth_deg, double distance_m) {
  const double el = elevation_deg * kDegToRad, az = azimuth_deg * kDegToRad;
  return target_in_world + distance_m * Eigen::Vector3d(std::cos(el) * std::cos(az),
                                                        std::cos(el) * std::sin(az), std::sin(el));
}

std::vector<Pose> OrbitCameras(const Eigen::Vector3d& target_in_world,
                               const std::vector<double>& elevations_deg,
                               const std::vector<double>& azimuths_deg, double distance_m) {
  std::vector<Pose> cameras;
  for (double elevation : elevations_deg)
    for (double azimuth : azimuths_deg)
      cameras.push_back(WorldFromCamLookingAt(
          OrbitEye(target_in_world, elevation, azimuth, distance_m), target_in_world));
  return cameras;
}

std::vector<Pose> SampleTrajectory(const std::vector<Waypoint>& waypoints, double fps,
                                   double duration_s) {
  POSEBENCH_CHECK(waypoints.size() >= 2) << "a trajectory needs at least 2 waypoints";
  POSEBENCH_CHECK(fps > 0 && duration_s > 0) << "fps and duration must be positive";
  const int frames = static_cast<int>(std::lround(duration_s * fps)) + 1;
  const int segments = static_cast<int>(waypoints.size()) - 1;
  auto at = [&](int i, bool eye) -> const Eigen::Vector3d& {
    const int clamped = std::clamp(i, 0, segments);
    return eye ? waypoints[clamped].eye_in_world : waypoints[clamped].target_in_world;
  };
  std::vector<Pose> poses;
  poses.reserve(frames);
  for (int f = 0; f < frames; ++f) {
    const double u = frames == 1 ? 0.0 : double(f) / (frames - 1) * segments;
    const int k = std::min(static_cast<int>(std::floor(u)), segments - 1);
    const double s = u - k;
    const Eigen::Vector3d eye =
        CatmullRom(at(k - 1, true), at(k, true), at(k + 1, true), at(k + 2, true), s);
    const Eigen::Vector3d target =
        CatmullRom(at(k - 1, false), at(k, false), at(k + 1, false), at(k + 2, false), s);
    poses.push_back(WorldFromCamLookingAt(eye, target));
  }
  return poses;
}

}  // namespace posebench::sim
