#pragma once
// From a rendered frame to a BOP frame: images, ground-truth poses, masks and visibility, the
// one conversion every rig (turntable, cluttered scenes, occlusion sweeps) uses.

#include <vector>

#include "core/bop/bop_dataset.h"
#include "core/pose.h"
#include "sim/sensor/render_world.h"

namespace posebench::pipelines {

// An object of the frame that gets a ground-truth entry.
struct GroundTruthInstance {
  int instance_id = 0;  // its id in the RenderWorld
  int obj_id = 0;       // BOP object id (models/obj_{obj_id:06d}.ply)
  Pose cam_from_model;  // in the BOP model frame (bounding-box centered)
};

// The BOP frame of `rendered`: noisy color and depth as the sensor delivers them, one gt entry
// per instance (in the given order), full and visible masks and gt_info computed the
// bop_toolkit way from the instance's render alone (RenderedFrame::objects).
BopFrame MakeBopFrame(const sim::RenderedFrame& rendered, int im_id, const Pose& cam_from_world,
                      const std::vector<GroundTruthInstance>& instances);

}  // namespace posebench::pipelines
