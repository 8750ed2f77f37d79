#include "pipelines/datagen/bop_frames.h"

#include "core/bop/gt_info.h"
#include "core/error.h"

namespace posebench::pipelines {

using sim::ObjectRender;
using sim::RenderedFrame;

BopFrame MakeBopFrame(const RenderedFrame& rendered, int im_id, const Pose& cam_from_world,
                      const std::vector<GroundTruthInstance>& instances) {
  BopFrame frame;
  frame.im_id = im_id;
  frame.rgbd = rendered.frame;
  // The dataset's world (the turntable's, the arrangement's), not necessarily the render world.
  frame.rgbd.cam_from_world = cam_from_world;
  const CameraIntrinsics& k = frame.rgbd.intrinsics;
  for (const GroundTruthInstance& instance : instances) {
    frame.gt.push_back({instance.obj_id, instance.cam_from_model});
    // The object alone, on its tight box of bop_toolkit's 3x canvas (it can reach outside the
    // image, so px_count_all and visib_fract count the part the border cuts off).
    const ObjectRender* alone = nullptr;
    for (const ObjectRender& object : rendered.objects)
      if (object.instance_id == instance.instance_id) alone = &object;
    POSEBENCH_CHECK(alone != nullptr)
        << "instance " << instance.instance_id << " has no render alone (render_alone = false?)";
    cv::Mat mask, mask_visib;
    frame.gt_info.push_back(ComputeGroundTruthInfo(frame.rgbd.depth_m, alone->depth_alone_m, k,
                                                   &mask, &mask_visib, -alone->bbox_alone.tl()));
    frame.masks.push_back(mask);
    frame.masks_visib.push_back(mask_visib);
  }
  return frame;
}

}  // namespace posebench::pipelines
