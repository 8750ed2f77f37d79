#pragma once
// Test scenes for the depth features: a table (z = 0 in the world, a 1 m square) with boxes and
// ellipsoids on it, ray cast analytically (recognizer tests may not use the renderer).

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/pose.h"
#include "core/rgbd_frame.h"

namespace posebench::recognizer {

struct TableSolid {
  enum Kind { kBox, kEllipsoid } kind = kBox;
  Eigen::Vector3d size_m = Eigen::Vector3d::Constant(0.1);  // box: sides; ellipsoid: semi-axes
  Pose world_from_solid;                                    // the solid's center and axes
};

// The first hit (ray parameter) of the ray origin + t dir (solid frame) with the solid, t > 0.
inline double HitSolid(const TableSolid& solid, const Eigen::Vector3d& origin,
                       const Eigen::Vector3d& dir) {
  if (solid.kind == TableSolid::kEllipsoid) {
    const Eigen::Vector3d o = origin.cwiseQuotient(solid.size_m),
                          d = dir.cwiseQuotient(solid.size_m);
    const double a = d.squaredNorm(), b = 2 * o.dot(d), c = o.squaredNorm() - 1;
    const double disc = b * b - 4 * a * c;
    if (disc < 0) return 1e30;
    const double t = (-b - std::sqrt(disc)) / (2 * a);
    return t > 0 ? t : 1e30;
  }
  const Eigen::Vector3d half = 0.5 * solid.size_m;
  double t0 = 0, t1 = 1e30;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir(a)) < 1e-12) {
      if (origin(a) < -half(a) || origin(a) > half(a)) return 1e30;
      continue;
    }
    double ta = (-half(a) - origin(a)) / dir(a), tb = (half(a) - origin(a)) / dir(a);
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
    if (t0 > t1) return 1e30;
  }
  return t0 > 0 ? t0 : 1e30;
}

// Kinect-v1 depth of the table and the solids seen from cam_from_world (no noise).
inline RgbdFrame RenderTable(const std::vector<TableSolid>& solids, const Pose& cam_from_world) {
  RgbdFrame frame;
  frame.intrinsics = CameraIntrinsics::KinectV1();
  const int w = frame.intrinsics.width_px, h = frame.intrinsics.height_px;
  frame.depth_m = cv::Mat(h, w, CV_32F, cv::Scalar(0));
  const Pose world_from_cam = cam_from_world.Inverse();
  const Eigen::Vector3d origin = world_from_cam.translation();
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      // z_cam = 1 along the ray, so its parameter t is the depth.
      const Eigen::Vector3d dir =
          world_from_cam.RotationMatrix() * frame.intrinsics.Unproject(Eigen::Vector2d(u, v), 1.0);
      double t_hit = 1e30;
      for (const TableSolid& solid : solids) {
        const Pose solid_from_world = solid.world_from_solid.Inverse();
        t_hit = std::min(t_hit, HitSolid(solid, solid_from_world * origin,
                                         solid_from_world.RotationMatrix() * dir));
      }
      if (dir.z() < 0) {
        const double t_table = -origin.z() / dir.z();
        const Eigen::Vector3d p = origin + t_table * dir;
        if (std::abs(p.x()) < 0.5 && std::abs(p.y()) < 0.5) t_hit = std::min(t_hit, t_table);
      }
      if (t_hit < 1e29) frame.depth_m.at<float>(v, u) = float(t_hit);
    }
  return frame;
}

// A camera distance_m from target, at an azimuth and elevation (radians), looking at it, its x
// axis horizontal.
inline Pose CamLookingAt(const Eigen::Vector3d& target, double distance_m, double azimuth_rad,
                         double elevation_rad) {
  const Eigen::Vector3d eye =
      target + distance_m * Eigen::Vector3d(std::cos(azimuth_rad) * std::cos(elevation_rad),
                                            std::sin(azimuth_rad) * std::cos(elevation_rad),
                                            std::sin(elevation_rad));
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Matrix3d world_r_cam;
  world_r_cam << x, z.cross(x), z;
  return Pose(world_r_cam, eye).Inverse();
}

}  // namespace posebench::recognizer
