#pragma once
// CameraIntrinsics: a pinhole camera in OpenCV's frame (x right, y down, z forward).
// Pixel (u, v) = (0, 0) is the center of the top-left pixel, so a W x H image has its optical
// center at ((W-1)/2, (H-1)/2) when centered (the Kinect v1 profile: cx = 319.5, cy = 239.5).

#include <Eigen/Core>

namespace posebench {

struct CameraIntrinsics {
  double fx = 525.0;    // focal length along x, pixels
  double fy = 525.0;    // focal length along y, pixels
  double cx = 319.5;    // principal point, pixels
  double cy = 239.5;    // principal point, pixels
  int width_px = 640;   // image width, pixels (1..kMaxSizePx)
  int height_px = 480;  // image height, pixels (1..kMaxSizePx)

  static constexpr int kMaxSizePx = 4096;
  // The principal point may lie outside the image (a shifted lens), but not absurdly far.
  static constexpr double kMaxPrincipalPointPx = 1e6;
  // The largest |u - cx| / fx (and |v - cy| / fy) at the image edge: 89.994 deg off the axis.
  // Wider is no pinhole camera, and far wider gives infinite ray directions.
  static constexpr double kMaxRaySlope = 1e4;

  // Microsoft Kinect v1 / PrimeSense at 640x480 (the RGB-D Object Dataset's sensor).
  static CameraIntrinsics KinectV1() { return CameraIntrinsics{}; }

  // Throws InputError naming the field when a value is impossible.
  void Check() const;

  // Pixel coordinates of a point in the camera frame; requires z > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& x_in_cam) const {
    return {fx * x_in_cam.x() / x_in_cam.z() + cx, fy * x_in_cam.y() / x_in_cam.z() + cy};
  }
  // The point at depth Z = depth_m (along the optical axis, not the ray) seen at a pixel.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double depth_m) const {
    return {(pixel.x() - cx) / fx * depth_m, (pixel.y() - cy) / fy * depth_m, depth_m};
  }
  // Is the pixel center inside the image? Pixel (u, v) covers [u-0.5, u+0.5) x [v-0.5, v+0.5).
  bool Contains(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width_px - 0.5 &&
           pixel.y() < height_px - 0.5;
  }
  Eigen::Matrix3d K() const {
    Eigen::Matrix3d k;
    k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
    return k;
  }
  bool operator==(const CameraIntrinsics&) const = default;
};

}  // namespace posebench
