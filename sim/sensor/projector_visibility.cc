// The projector proof: the epipolar scan of a frame's depth rows (README.md, "Projector
// visibility", has the derivation the names below follow: w, k, bound, passed, gap, outside).
#include "sim/sensor/projector_visibility.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/rgbd_frame.h"

namespace posebench::sim::internal {

bool SegmentMissesBoxes(const std::vector<CameraBox>& boxes, const Eigen::Vector3d& from,
                        const Eigen::Vector3d& to, double t0, double t1) {
  for (const CameraBox& box : boxes) {
    const Eigen::Vector3d start = box.axes.transpose() * (from - box.center);
    const Eigen::Vector3d along = box.axes.transpose() * (to - from);
    double t_min = t0, t_max = t1;
    for (int axis = 0; axis < 3 && t_min <= t_max; ++axis) {
      const double h = box.half_size[axis], o = start[axis], d = along[axis];
      if (d == 0) {
        if (std::abs(o) > h) t_max = -1;  // parallel to this slab and outside it
        continue;
      }
      double ta = (-h - o) / d, tb = (h - o) / d;
      if (ta > tb) std::swap(ta, tb);
      t_min = std::max(t_min, ta);
      t_max = std::min(t_max, tb);
    }
    if (t_min <= t_max) return false;
  }
  return true;
}

BeyondEdge ObjectsBeyondEdge(const std::vector<ObjectBox>& objects, const CameraIntrinsics& k,
                             bool right) {
  const double x_edge = ((right ? k.width_px - 1 : 0) - k.cx) / k.fx;
  double z_min = std::numeric_limits<double>::infinity();
  BeyondEdge result;
  for (const ObjectBox& object : objects) {
    const Pose& cam_from_object = object.cam_from_object;
    const Eigen::AlignedBox3f& box = object.box;
    const std::array<Eigen::Vector3d, 8> corners = BoxCornersInCam(cam_from_object, box);
    std::array<double, 8> beyond;  // > 0 beyond the plane
    bool any_beyond = false;
    for (int c = 0; c < 8; ++c) {
      beyond[c] = (right ? 1 : -1) * (corners[c].x() - x_edge * corners[c].z());
      any_beyond |= beyond[c] > 0;
    }
    if (!any_beyond) continue;
    // The box's part beyond the plane is convex: its least depth is at a corner beyond the
    // plane or where an edge of the box crosses it (corners c and c ^ bit share an edge).
    for (int c = 0; c < 8; ++c) {
      if (beyond[c] > 0) z_min = std::min(z_min, corners[c].z());
      for (int bit = 1; bit < 8; bit <<= 1) {
        const int d = c ^ bit;
        if (d < c || (beyond[c] > 0) == (beyond[d] > 0)) continue;
        const double t = beyond[c] / (beyond[c] - beyond[d]);
        z_min = std::min(z_min, corners[c].z() + t * (corners[d].z() - corners[c].z()));
      }
    }
    CameraBox cam_box;
    cam_box.center = cam_from_object * box.center().cast<double>();
    cam_box.axes = cam_from_object.RotationMatrix();
    // A margin far above float rounding: Embree's hits lie within the mesh's box.
    cam_box.half_size = box.sizes().cast<double>() / 2 +
                        Eigen::Vector3d::Constant(1e-6 + 1e-5 * cam_box.center.norm());
    result.boxes.push_back(cam_box);
  }
  result.inv_depth = z_min <= 0          ? std::numeric_limits<float>::infinity()
                     : std::isinf(z_min) ? 0.0f
                                         : static_cast<float>(1 / z_min);
  return result;
}

void ProveProjectorRows(const PixelGrid& grid, const Eigen::Vector3f& projector_in_cam,
                        const BeyondEdge& beyond_edge, const cv::Mat& depth_m, int row_begin,
                        int row_end, cv::Mat& projector_visible,
                        const TraceProjectorSegment& trace) {
  const float b = projector_in_cam.x();
  // A margin in k (normalized image units; a pixel is 1 / fx): ties count as occluded.
  constexpr float kMargin = 1e-5f;
  // Neighbouring columns whose inverse depths differ by more than this fraction are taken to
  // be on two surfaces (on one surface they differ by 1 % only at about 80 deg incidence).
  constexpr float kDepthJump = 0.01f;
  // How much nearer than P's slope predicts (a fraction of P's inverse depth) the next column
  // may be before it counts as a crease.
  constexpr float kCrease = 1e-3f;
  const bool toward_right = b > 0;
  const float sign = toward_right ? 1.0f : -1.0f;
  const float x_edge = grid.ImageX(toward_right ? grid.width - 1 : 0);
  constexpr float kInfinity = std::numeric_limits<float>::infinity();
  const float inv_b = 1 / b;
  // Per column: 1 = a depth jump or crease in P's own gap, 2 = the segment leaves the image
  // near an object beyond it, 3 = both; in `candidate` 4 = a sample stands in front.
  std::vector<float> w_padded(grid.width + 2, 0.0f), bound(grid.width), passed(grid.width),
      key_margin(grid.width), gap_or_outside(grid.width), candidate(grid.width);
  const float gap_x = grid.inv_fx * std::abs(inv_b);  // a column in x over |b|
  for (int y = row_begin; y < row_end; ++y) {
    const float* depth = depth_m.ptr<float>(y);
    std::uint8_t* lit = projector_visible.ptr<std::uint8_t>(y);
    const float dy = grid.ImageY(y);
    // With sign = +1 for b > 0 and -1 for b < 0, a point Q stands in front of P's segment
    // where sign k_Q < sign k_P. Per column, in plain loops that the compiler turns into vector
    // code: the inverse depth w; the key k of the column's hit; `bound`, the least key of the
    // column's hit and of its gap toward the projector; whether that gap holds a depth jump or
    // a concave crease; whether the segment leaves the image nearer than an object beyond it.
    // Then `passed`, the least bound of the columns between P and the projector.
    // w_padded[x + 1] is column x's; the columns beyond the image have none.
    float* w = w_padded.data() + 1;
    for (int x = 0; x < grid.width; ++x) w[x] = HasDepth(depth[x]) ? 1.0f / depth[x] : 0.0f;
    // Neighbours toward (`ahead`) and away from the projector.
    const int ahead = toward_right ? 1 : -1;
    for (int x = 0; x < grid.width; ++x) {
      const float dx = grid.ImageX(x);
      const float w_ahead = w[x + ahead], w_behind = w[x - ahead];
      const float near = std::max(w[x], w_ahead);
      bound[x] = near > 0 ? sign * (dx - b * near) : kInfinity;
      key_margin[x] = sign * (dx - b * w[x]) + kMargin;
      const bool jump = w_ahead - w[x] > kDepthJump * w_ahead;
      const bool crease = w_ahead - w[x] > w[x] - w_behind + kCrease * w[x];
      const bool outside = w[x] + (x_edge - dx) * inv_b < beyond_edge.inv_depth;
      gap_or_outside[x] = (jump | crease ? 1.0f : 0.0f) + (outside ? 2.0f : 0.0f);
    }
    float passed_bound = kInfinity;
    for (int step = 0; step < grid.width; ++step) {
      const int x = toward_right ? grid.width - 1 - step : step;
      passed[x] = passed_bound;
      passed_bound = std::min(passed_bound, bound[x]);
    }
    for (int x = 0; x < grid.width; ++x)
      candidate[x] = passed[x] < key_margin[x] ? 4.0f : gap_or_outside[x];

    for (int x = 0; x < grid.width; ++x) {
      if (candidate[x] == 0 || !HasDepth(depth[x]) || lit[x] == 0) continue;
      const float z = depth[x];
      const float dx = grid.ImageX(x);
      // Which part of the segment the image cannot vouch for, as ray parameters from the
      // projector (0) to P (1): all of it where something stands in front; else near the
      // projector beyond the image's edge, which it leaves at t = w_P / (w_P + (x_edge -
      // x_P) / b), and near P in its own gap, from the next column's t on (1 / fx in x).
      float t_begin = 0.0f, t_end = 1.0f - kShadowRayShortening;
      if (candidate[x] < 4) {
        bool gap = candidate[x] != 2, outside = candidate[x] >= 2;
        const float w_p = 1.0f / z;
        if (outside) {
          // Where the part beyond the edge misses every box that reaches there, nothing
          // there is in the way.
          const double t_edge = 1.01 * w_p / (w_p + (x_edge - dx) * inv_b);
          if (SegmentMissesBoxes(beyond_edge.boxes, projector_in_cam.cast<double>(),
                                 double(z) * Eigen::Vector3d(dx, dy, 1), 0.0, t_edge)) {
            if (!gap) continue;
            outside = false;
          }
        }
        if (gap && !outside) t_begin = 0.99f * w_p / (w_p + gap_x);
        if (outside && !gap) t_end = std::min(1.01f * w_p / (w_p + (x_edge - dx) * inv_b), t_end);
      }
      if (trace(x, y, t_begin, t_end)) lit[x] = 0;
    }
  }
}

}  // namespace posebench::sim::internal
