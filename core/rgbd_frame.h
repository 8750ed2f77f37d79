#pragma once
// RgbdFrame: what a depth camera delivers, real or simulated. The recognizer consumes only this.

#include <optional>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/pose.h"

namespace posebench {

// Depth value meaning "no return" (no surface, out of range, shadowed, dropped by noise).
inline constexpr float kNoDepth = 0.0f;
inline bool HasDepth(float depth_m) { return depth_m > kNoDepth; }

struct RgbdFrame {
  cv::Mat color_bgr;  // CV_8UC3, BGR, height_px x width_px
  cv::Mat depth_m;    // CV_32F, Z along the optical axis in meters, kNoDepth = no return
  CameraIntrinsics intrinsics;
  // The camera's pose when known (rig, SLAM, SfM), in BOP's direction (scene_camera.json's
  // cam_R_w2c, cam_t_w2c), so that a frame read from a dataset carries it as stored.
  std::optional<Pose> cam_from_world;
};

}  // namespace posebench
