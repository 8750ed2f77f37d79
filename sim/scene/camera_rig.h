#pragma once
// Camera placements shared by the rigs: look-at, orbits around a target, and smooth trajectories
// sampled at a frame rate (for recognizers that build a scene model over many frames).
// World frame: z up. Camera frame: OpenCV's (x right, y down, z forward).

#include <vector>

#include <Eigen/Core>

#include "core/pose.h"

namespace posebench::sim {

// world_from_cam of a camera at eye_in_world whose optical axis passes through target_in_world,
// with the image's "up" (-y) as close to up_in_world as possible. Throws CheckError when the eye
// is on the target or the axis is parallel to up.
Pose WorldFromCamLookingAt(const Eigen::Vector3d& eye_in_world,
                           const Eigen::Vector3d& target_in_world,
                           const Eigen::Vector3d& up_in_world = Eigen::Vector3d::UnitZ());

// The eye position at an elevation (degrees above the horizontal plane of the target) and
// azimuth (degrees counter-clockwise from +x seen from above) at distance_m from the target.
Eigen::Vector3d OrbitEye(const Eigen::Vector3d& target_in_world, double elevation_deg,
                         double azimuth_deg, double distance_m);

// Every (elevation, azimuth) pair, elevation-major, looking at the target.
std::vector<Pose> OrbitCameras(const Eigen::Vector3d& target_in_world,
                               const std::vector<double>& elevations_deg,
                               const std::vector<double>& azimuths_deg, double distance_m);

struct Waypoint {
  Eigen::Vector3d eye_in_world;
  Eigen::Vector3d target_in_world;
};

// A smooth (C1, Catmull-Rom) path through the waypoints, passing each at equal time intervals,
// sampled at fps for duration_s: round(duration_s * fps) + 1 frames, the first at waypoint 0 and
// the last at the final waypoint. Needs at least 2 waypoints.
std::vector<Pose> SampleTrajectory(const std::vector<Waypoint>& waypoints, double fps,
                                   double duration_s);

}  // namespace posebench::sim
