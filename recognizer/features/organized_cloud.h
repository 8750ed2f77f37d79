#pragma once
// A depth image as an organized cloud with surface normals, shared by ppf and liu: one normal
// estimator for every method that needs per-pixel normals.
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace posebench::recognizer {

struct OrganizedCloud {
  int width = 0, height = 0;
  // Per pixel, row-major, in the camera frame. A pixel is valid when it has a depth within the
  // range and a normal; invalid pixels hold NaN.
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;  // unit, turned toward the camera
  std::vector<std::uint8_t> valid;
  int pixel(int u, int v) const { return v * width + u; }
};

// PCL's integral-image normals (AVERAGE_3D_GRADIENT, max depth change 0.02, smoothing 10 px) of
// the pixels with depth in [min_depth_m, max_depth_m].
OrganizedCloud ComputeOrganizedCloud(const cv::Mat& depth_m, const CameraIntrinsics& intrinsics,
                                     double min_depth_m, double max_depth_m);

}  // namespace posebench::recognizer
