#pragma once
// Test support: depth images ray-cast analytically from boxes on a table (z = 0), for the
// recognizer's tests, which may not use the renderer (sim/).

#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/mesh.h"
#include "core/pose.h"
#include "core/rgbd_frame.h"
#include "core/util.h"
#include "recognizer/verify/verification.h"

namespace posebench::recognizer {

// An axis-aligned box mesh centred at the origin (outward, counter-clockwise triangles).
inline Mesh BoxMesh(const Eigen::Vector3f& size_m) {
  Mesh mesh;
  const Eigen::Vector3f h = 0.5f * size_m;
  for (int i = 0; i < 8; ++i)
    mesh.positions_m.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                                  (i & 4) ? h.z() : -h.z());
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    mesh.triangles.push_back({std::uint32_t(f[0]), std::uint32_t(f[1]), std::uint32_t(f[2])});
    mesh.triangles.push_back({std::uint32_t(f[0]), std::uint32_t(f[2]), std::uint32_t(f[3])});
  }
  mesh.normals.assign(8, Eigen::Vector3f::UnitZ());
  mesh.triangle_materials.assign(mesh.triangles.size(), 0);
  mesh.materials.resize(1);
  return mesh;
}

// Ray-box distance along a ray in the box frame (slabs), or nothing.
inline std::optional<double> HitBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                    const Eigen::Vector3d& half) {
  double t0 = 0, t1 = 1e9;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir(a)) < 1e-12) {
      if (std::abs(origin(a)) > half(a)) return std::nullopt;
      continue;
    }
    double ta = (-half(a) - origin(a)) / dir(a), tb = (half(a) - origin(a)) / dir(a);
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return std::nullopt;
  }
  return t0;
}

struct BoxWorld {
  std::vector<std::pair<Pose, Eigen::Vector3d>> boxes;  // world_from_box, size (m)
  bool table = true;                                    // the plane z = 0
  std::optional<cv::Vec3b> color_bgr;                   // every pixel's color; none = no image
};

// The depth (and a uniform color when given) a pinhole camera (default intrinsics) at
// world_from_cam sees.
inline DepthView RenderBoxes(const BoxWorld& world, const Pose& world_from_cam) {
  DepthView view;
  view.intrinsics = CameraIntrinsics();
  view.cam_from_world = world_from_cam.Inverse();
  const CameraIntrinsics& k = view.intrinsics;
  view.depth_m = cv::Mat(k.height_px, k.width_px, CV_32F, cv::Scalar(kNoDepth));
  if (world.color_bgr)
    view.color_bgr = cv::Mat(k.height_px, k.width_px, CV_8UC3, cv::Scalar(*world.color_bgr));
  const Eigen::Vector3d origin = world_from_cam.translation();
  for (int v = 0; v < k.height_px; ++v) {
    for (int u = 0; u < k.width_px; ++u) {
      const Eigen::Vector3d ray_cam = k.Unproject({double(u), double(v)}, 1.0);  // z = 1
      const Eigen::Vector3d dir = world_from_cam.RotationMatrix() * ray_cam;
      double best = 1e9;
      if (world.table && dir.z() < 0) best = -origin.z() / dir.z();
      for (const auto& [world_from_b, size] : world.boxes) {
        const Pose b_from_world = world_from_b.Inverse();
        const auto t =
            HitBox(b_from_world * origin, b_from_world.RotationMatrix() * dir, 0.5 * size);
        if (t && *t > 0) best = std::min(best, *t);
      }
      if (best < 5) view.depth_m.at<float>(v, u) = float(best);  // z along the axis: ray z = 1
    }
  }
  return view;
}

// A camera at `distance_m` looking at the target from azimuth/elevation (degrees).
inline Pose LookAt(const Eigen::Vector3d& target, double azimuth_deg, double elevation_deg,
                   double distance_m) {
  const double a = azimuth_deg * kDegToRad, e = elevation_deg * kDegToRad;
  const Eigen::Vector3d eye =
      target + distance_m * Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a),
                                            std::sin(e));
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r << x, y, z;
  return Pose(r, eye);
}

}  // namespace posebench::recognizer
