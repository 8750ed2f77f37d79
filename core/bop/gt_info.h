#pragma once
// The masks and scene_gt_info.json values of an instance, computed as bop_toolkit computes them.

#include <opencv2/core.hpp>

#include "core/bop/bop_dataset.h"
#include "core/camera.h"

namespace posebench {

// bop_toolkit's visibility tolerance (calc_gt_info.py / calc_gt_masks.py, delta = 15 mm).
inline constexpr double kBopVisibilityDeltaM = 0.015;

// Masks and scene_gt_info values of one instance, computed as bop_toolkit does
// (scripts/calc_gt_info.py, calc_gt_masks.py, bop_toolkit_lib/visibility.py, visib_mode 'bop19'):
// both depth maps are turned into distances from the camera center (misc.depth_im_to_dist_im);
// an object pixel is visible where the scene has no depth or dist_object - dist_scene <= delta.
//  - scene_depth_m: CV_32F frame-sized scene depth, 0 = none. It is first rounded to the stored
//    depth PNG unit (depth_scale_mm; 0 = no rounding) so that the result equals what bop_toolkit
//    computes from the written files.
//  - object_depth_m: CV_32F depth of the object rendered alone, 0 where it is not, over any
//    rectangle of the image plane: the frame's top-left pixel is at frame_origin_px in it (may
//    be negative or beyond it); frame pixels it does not cover have no object; empty = no
//    silhouette. px_count_all and bbox_obj count all of it: bop_toolkit renders a 3x canvas
//    (frame at (width, height)) so that they include the silhouette outside the image; a
//    frame-sized render with origin (0, 0) counts only what is inside.
//  - mask, mask_visib (optional): frame-sized CV_8U 0/255 outputs.
// As in calc_gt_info.py, bbox_obj stays -1s when no pixel is visible, and w = max_x - min_x.
BopGroundTruthInfo ComputeGroundTruthInfo(const cv::Mat& scene_depth_m,
                                          const cv::Mat& object_depth_m,
                                          const CameraIntrinsics& intrinsics, cv::Mat* mask,
                                          cv::Mat* mask_visib, cv::Point frame_origin_px = {0, 0},
                                          double delta_m = kBopVisibilityDeltaM,
                                          double depth_scale_mm = kBopDepthScaleMm);

}  // namespace posebench
