#pragma once
// What the pieces of RenderWorld share (render_world.cc, which alone includes Embree, and the
// Embree-free projector_visibility.cc). Not part of the sensor's interface.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "core/camera.h"
#include "core/pose.h"

namespace posebench::sim::internal {

// A frame's pixel grid as the passes trace it, in float: pixel (x, y) is traced through its
// center, along the camera-frame direction (ImageX(x), ImageY(y), 1).
struct PixelGrid {
  int width = 0, height = 0;
  float inv_fx = 0, inv_fy = 0, cx = 0, cy = 0;

  explicit PixelGrid(const CameraIntrinsics& k)
      : width(k.width_px),
        height(k.height_px),
        inv_fx(static_cast<float>(1 / k.fx)),
        inv_fy(static_cast<float>(1 / k.fy)),
        cx(static_cast<float>(k.cx)),
        cy(static_cast<float>(k.cy)) {}

  // A pixel column's and row's normalized image coordinates (x / z and y / z of its ray).
  float ImageX(int x) const { return (static_cast<float>(x) - cx) * inv_fx; }
  float ImageY(int y) const { return (static_cast<float>(y) - cy) * inv_fy; }
  // The camera-frame direction of a pixel's ray, with Z = 1 so that the ray parameter is depth.
  Eigen::Vector3f DirectionInCam(int x, int y) const { return {ImageX(x), ImageY(y), 1.0f}; }
};

// The 8 corners of an object-frame box in the camera frame.
inline std::array<Eigen::Vector3d, 8> BoxCornersInCam(const Pose& cam_from_object,
                                                      const Eigen::AlignedBox3f& box) {
  std::array<Eigen::Vector3d, 8> corners;
  for (int c = 0; c < 8; ++c)
    corners[c] = cam_from_object *
                 box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c)).cast<double>();
  return corners;
}

}  // namespace posebench::sim::internal
