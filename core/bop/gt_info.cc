#include "core/bop/gt_info.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/bop/bop_dataset_internal.h"
#include "core/bop/bop_images.h"
#include "core/error.h"
#include "core/rgbd_frame.h"
#include "core/util.h"

namespace posebench {

using internal::DepthToUnits;

BopGroundTruthInfo ComputeGroundTruthInfo(const cv::Mat& scene_depth_m,
                                          const cv::Mat& object_depth_m,
                                          const CameraIntrinsics& intrinsics, cv::Mat* mask,
                                          cv::Mat* mask_visib, cv::Point frame_origin_px,
                                          double delta_m, double depth_scale_mm) {
  const int width = intrinsics.width_px, height = intrinsics.height_px;
  POSEBENCH_CHECK(scene_depth_m.empty() ||
                  (scene_depth_m.type() == CV_32FC1 && scene_depth_m.cols == width &&
                   scene_depth_m.rows == height))
      << "scene depth must be CV_32F " << width << "x" << height;
  POSEBENCH_CHECK(object_depth_m.empty() || object_depth_m.type() == CV_32FC1)
      << "object depth must be CV_32F";
  POSEBENCH_CHECK(delta_m >= 0 && depth_scale_mm >= 0);
  // The frame's rows and columns that the render covers; elsewhere there is no object.
  const cv::Rect covered =
      cv::Rect(-frame_origin_px.x, -frame_origin_px.y, object_depth_m.cols, object_depth_m.rows) &
      cv::Rect(0, 0, width, height);

  BopGroundTruthInfo info;
  // Full silhouette over the whole canvas (calc_gt_info.py: depth_gt_large > 0).
  int min_x = INT32_MAX, min_y = INT32_MAX, max_x = INT32_MIN, max_y = INT32_MIN;
  for (int r = 0; r < object_depth_m.rows; ++r) {
    const float* row = object_depth_m.ptr<float>(r);
    for (int c = 0; c < object_depth_m.cols; ++c) {
      if (!(row[c] > 0)) continue;
      ++info.px_count_all;
      min_x = std::min(min_x, c - frame_origin_px.x);
      max_x = std::max(max_x, c - frame_origin_px.x);
      min_y = std::min(min_y, r - frame_origin_px.y);
      max_y = std::max(max_y, r - frame_origin_px.y);
    }
  }

  // Visibility as visibility._estimate_visib_mask(..., 'bop19') with bop_toolkit's arithmetic:
  // depths in float32 mm (the loaded PNG times depth_scale), distances in float64, their
  // difference in float32, compared with delta.
  cv::Mat silhouette = cv::Mat::zeros(height, width, CV_8UC1);
  cv::Mat visible = cv::Mat::zeros(height, width, CV_8UC1);
  const float delta_mm = static_cast<float>(delta_m * kMmPerM);
  const float scale_mm = static_cast<float>(depth_scale_mm);
  int visib_min_x = INT32_MAX, visib_min_y = INT32_MAX, visib_max_x = INT32_MIN,
      visib_max_y = INT32_MIN;
  for (int r = covered.y; r < covered.y + covered.height; ++r) {
    const float* object_row = object_depth_m.ptr<float>(r + frame_origin_px.y) + frame_origin_px.x;
    const float* scene_row = scene_depth_m.empty() ? nullptr : scene_depth_m.ptr<float>(r);
    const double ray_y = (r - intrinsics.cy) / intrinsics.fy;
    for (int c = covered.x; c < covered.x + covered.width; ++c) {
      if (!(object_row[c] > 0)) continue;
      silhouette.at<std::uint8_t>(r, c) = 255;
      float scene_mm = 0;
      if (scene_row) {
        scene_mm = depth_scale_mm > 0
                       ? static_cast<float>(DepthToUnits(scene_row[c], depth_scale_mm)) * scale_mm
                       : (HasDepth(scene_row[c]) ? static_cast<float>(scene_row[c] * kMmPerM) : 0);
      }
      if (scene_mm > 0) ++info.px_count_valid;
      const double ray_x = (c - intrinsics.cx) / intrinsics.fx;
      auto distance = [&](double depth) {
        const double x = ray_x * depth, y = ray_y * depth;
        return std::sqrt(x * x + y * y + depth * depth);
      };
      const float object_mm = static_cast<float>(object_row[c] * kMmPerM);
      const double scene_distance = distance(scene_mm);
      const float difference =
          static_cast<float>(distance(object_mm)) - static_cast<float>(scene_distance);
      if (scene_distance == 0 || difference <= delta_mm) {
        visible.at<std::uint8_t>(r, c) = 255;
        ++info.px_count_visib;
        visib_min_x = std::min(visib_min_x, c);
        visib_max_x = std::max(visib_max_x, c);
        visib_min_y = std::min(visib_min_y, r);
        visib_max_y = std::max(visib_max_y, r);
      }
    }
  }
  info.visib_fract = info.px_count_all > 0 ? double(info.px_count_visib) / info.px_count_all : 0.0;
  // calc_gt_info.py fills both boxes only when some pixel is visible; w = max - min (no +1).
  if (info.px_count_visib > 0) {
    info.bbox_obj = {min_x, min_y, max_x - min_x, max_y - min_y};
    info.bbox_visib = {visib_min_x, visib_min_y, visib_max_x - visib_min_x,
                       visib_max_y - visib_min_y};
  }
  if (mask) *mask = silhouette;
  if (mask_visib) *mask_visib = visible;
  return info;
}

}  // namespace posebench
