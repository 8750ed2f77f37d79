#pragma once
// Writing an RGB-D frame as a PCD point cloud (PCL's format, v0.7), without PCL.

#include <opencv2/core.hpp>
#include <string>

#include "core/rgbd_frame.h"

namespace posebench {

// The bytes of a PCD v0.7 file, binary: x y z (camera frame, meters), rgb (packed as PCL does),
// normals; one point per pixel of frame.depth_m with depth, row by row. A normal is
// normals_in_cam's at the pixel (CV_32FC3, unit, in the camera frame; may be empty); where it
// is 0 or absent (an exact render has no surface where the sensor's lateral noise moved a depth
// sample from a neighbour) it is NaN, PCL's "unknown".
std::string EncodePcd(const RgbdFrame& frame, const cv::Mat& normals_in_cam);

}  // namespace posebench
