// The Embree-free parts of RenderWorld's object renders (each object alone, for BOP's
// scene_gt_info): where on the canvas to trace, the depth beyond which the object is not, and
// the counts and crop of the finished render.
#include "sim/sensor/render_world_internal.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/rgbd_frame.h"
#include "sim/sensor/render_world.h"

namespace posebench::sim::internal {

cv::Rect ProjectedBox(const PixelGrid& f, const CameraIntrinsics& k, const Pose& cam_from_object,
                      const Eigen::AlignedBox3f& box) {
  double u_min = 1e30, u_max = -1e30, v_min = 1e30, v_max = -1e30;
  int behind = 0;
  for (const Eigen::Vector3d& p : BoxCornersInCam(cam_from_object, box)) {
    if (p.z() <= 1e-6) {
      ++behind;
      continue;
    }
    const Eigen::Vector2d uv = k.Project(p);
    u_min = std::min(u_min, uv.x());
    u_max = std::max(u_max, uv.x());
    v_min = std::min(v_min, uv.y());
    v_max = std::max(v_max, uv.y());
  }
  const cv::Rect canvas(-f.width, -f.height, 3 * f.width, 3 * f.height);
  if (behind == 8) return {};
  if (behind > 0) return canvas;
  // Pixel (u, v) covers [u - 0.5, u + 0.5); one pixel more on each side for rounding.
  const double x0 = std::max(double(canvas.x), std::floor(u_min - 1.5));
  const double y0 = std::max(double(canvas.y), std::floor(v_min - 1.5));
  const double x1 = std::min(double(canvas.x + canvas.width), std::ceil(u_max + 1.5));
  const double y1 = std::min(double(canvas.y + canvas.height), std::ceil(v_max + 1.5));
  if (x1 <= x0 || y1 <= y0) return {};
  return cv::Rect(int(x0), int(y0), int(x1 - x0), int(y1 - y0)) & canvas;
}

float AloneFarBound(const Pose& cam_from_object, const Eigen::AlignedBox3f& box) {
  double z_max = 0;
  for (const Eigen::Vector3d& corner : BoxCornersInCam(cam_from_object, box))
    z_max = std::max(z_max, corner.z());
  // A margin far above float rounding: Embree's hits lie within the mesh's box.
  return static_cast<float>(z_max * (1 + 1e-5) + 1e-6);
}

void SummarizeAloneRender(const PixelGrid& f, const cv::Mat& instance_ids, const cv::Rect& box,
                          const cv::Mat& alone_m, ObjectRender& o) {
  if (box.empty()) return;
  int x_min = box.width, x_max = -1, y_min = box.height, y_max = -1;
  for (int y = 0; y < box.height; ++y) {
    const float* alone = alone_m.ptr<float>(y);
    const int frame_y = y + box.y;
    const bool row_in_image = frame_y >= 0 && frame_y < f.height;
    const std::uint16_t* ids = row_in_image ? instance_ids.ptr<std::uint16_t>(frame_y) : nullptr;
    for (int x = 0; x < box.width; ++x) {
      const int frame_x = x + box.x;
      if (ids && frame_x >= 0 && frame_x < f.width && ids[frame_x] == o.instance_id)
        ++o.px_count_visib;
      if (!HasDepth(alone[x])) continue;
      ++o.px_count_all;
      x_min = std::min(x_min, x);
      x_max = std::max(x_max, x);
      y_min = std::min(y_min, y);
      y_max = std::max(y_max, y);
    }
  }
  if (o.px_count_all == 0) return;
  const cv::Rect tight(x_min, y_min, x_max - x_min + 1, y_max - y_min + 1);
  o.bbox_alone = tight + box.tl();
  o.depth_alone_m = alone_m(tight).clone();
}

}  // namespace posebench::sim::internal
