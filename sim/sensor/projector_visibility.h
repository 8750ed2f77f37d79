#pragma once
// Which hits of a frame a structured-light projector on the camera's x axis sees, proved from the
// frame's own depth rows where they can tell; the segments they cannot vouch for go to a callback
// that traces them (RenderWorld, against its Embree scene). Embree-free. Why the depth rows can
// tell, and what they cannot: README.md beside this file.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "sim/sensor/render_world_internal.h"

namespace posebench::sim::internal {

// Projector rays stop this fraction of the way short of the hit, so the hit's own surface does
// not count as an occluder (0.1 mm at 1 m).
inline constexpr float kShadowRayShortening = 1e-4f;

// An object's bounding box in the camera frame: center, unit axes (columns), half sizes.
struct CameraBox {
  Eigen::Vector3d center;
  Eigen::Matrix3d axes;
  Eigen::Vector3d half_size;
};

// Whether the segment from + t (to - from), t in [t0, t1], meets none of the boxes (slab test
// in each box's frame).
bool SegmentMissesBoxes(const std::vector<CameraBox>& boxes, const Eigen::Vector3d& from,
                        const Eigen::Vector3d& to, double t0, double t1);

// An object of the frame: its mesh's bounding box (object frame) and where the camera sees it.
struct ObjectBox {
  Pose cam_from_object;
  Eigen::AlignedBox3f box;
};

// What the projector proof needs to know of the space beyond the image's edge on the
// projector's side (ObjectsBeyondEdge).
struct BeyondEdge {
  float inv_depth = 0;           // 1 / the least depth of any box's part beyond the edge
  std::vector<CameraBox> boxes;  // the boxes of the objects that reach beyond it
};

// The objects whose bounding boxes reach beyond the image's last pixel column on the
// projector's side (right when `right`): beyond the plane x = x_edge z through the camera
// center and that column. `inv_depth` is 1 / the least depth of any box's part beyond it,
// infinity when such a part reaches the camera plane, 0 when no box reaches beyond.
BeyondEdge ObjectsBeyondEdge(const std::vector<ObjectBox>& objects, const CameraIntrinsics& k,
                             bool right);

// Traces the segment from the projector to pixel (x, y)'s hit over the ray parameters
// [t_begin, t_end] (0 at the projector, 1 at the hit); returns whether something occludes it.
using TraceProjectorSegment = std::function<bool(int x, int y, float t_begin, float t_end)>;

// Rows [row_begin, row_end) of projector_visible (CV_8U, 1 where the hit faces the projector):
// cleared where the projector, at projector_in_cam = (b, 0, 0) with b != 0, does not see the
// hit of depth_m (CV_32F, the exact Z, kNoDepth at misses). Proved from depth_m where it can
// tell, decided by `trace` elsewhere. beyond_edge = ObjectsBeyondEdge(objects, k, b > 0).
void ProveProjectorRows(const PixelGrid& grid, const Eigen::Vector3f& projector_in_cam,
                        const BeyondEdge& beyond_edge, const cv::Mat& depth_m, int row_begin,
                        int row_end, cv::Mat& projector_visible,
                        const TraceProjectorSegment& trace);

}  // namespace posebench::sim::internal
