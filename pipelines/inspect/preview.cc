#include "pipelines/inspect/preview.h"

#include <algorithm>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/rgbd_frame.h"

namespace posebench::pipelines {

int RunPreview(const PreviewOptions& options, std::ostream& out) {
  if (options.out_png.empty()) throw InputError("--out: no output file given");
  const BopReader reader(options.data_dir);
  const std::vector<int> scene_ids = reader.SceneIds(options.split);
  if (scene_ids.empty()) throw InputError(options.data_dir / options.split, "has no scenes");
  const int scene_id = options.scene_id < 0 ? scene_ids.front() : options.scene_id;
  if (std::find(scene_ids.begin(), scene_ids.end(), scene_id) == scene_ids.end())
    throw InputError("--scene: no scene " + std::to_string(scene_id) + " in " +
                     (options.data_dir / options.split).string());
  const BopScene scene = reader.ReadScene(options.split, scene_id);
  const std::vector<int> im_ids = scene.ImageIds();
  if (im_ids.empty())
    throw InputError("--scene: scene " + std::to_string(scene_id) + " has no images");
  const int im_id = options.im_id < 0 ? im_ids.front() : options.im_id;
  if (std::find(im_ids.begin(), im_ids.end(), im_id) == im_ids.end())
    throw InputError("--im: no image " + std::to_string(im_id) + " in scene " +
                     std::to_string(scene_id));
  const BopFrame frame = reader.ReadFrame(options.split, scene, im_id);

  // Depth: near = warm, far = cool, over the frame's own valid range.
  double min_m = 0, max_m = 0;
  const cv::Mat valid = frame.rgbd.depth_m > kNoDepth;
  cv::minMaxLoc(frame.rgbd.depth_m, &min_m, &max_m, nullptr, nullptr, valid);
  cv::Mat depth_8u;
  frame.rgbd.depth_m.convertTo(depth_8u, CV_8U, -255.0 / std::max(max_m - min_m, 1e-6),
                               255.0 * max_m / std::max(max_m - min_m, 1e-6));
  cv::Mat depth_bgr;
  cv::applyColorMap(depth_8u, depth_bgr, cv::COLORMAP_JET);
  depth_bgr.setTo(cv::Scalar(0, 0, 0), ~valid);

  // Masks: each object's visible part in its own color over the dimmed image.
  cv::Mat masks_bgr = frame.rgbd.color_bgr * 0.35;
  for (size_t g = 0; g < frame.masks_visib.size(); ++g) {
    cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(static_cast<int>(g * 37 % 180), 220, 255)), bgr;
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    masks_bgr.setTo(bgr.at<cv::Vec3b>(0, 0), frame.masks_visib[g]);
  }
  cv::Mat panel;
  cv::hconcat(std::vector<cv::Mat>{frame.rgbd.color_bgr, depth_bgr, masks_bgr}, panel);
  std::vector<unsigned char> png;
  cv::imencode(".png", panel, png);
  WriteFileAtomically(options.out_png,
                      std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  out << "wrote " << options.out_png.string() << ": scene " << scene_id << ", image " << im_id
      << ", " << frame.gt.size() << " objects, depth " << min_m << " .. " << max_m << " m\n";
  return 0;
}

}  // namespace posebench::pipelines
