#include "core/bop/bop_dataset.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset_internal.h"
#include "core/bop/bop_images.h"
#include "core/bop/bop_json.h"
#include "core/error.h"
#include "core/io/image_file.h"
#include "core/io/ply.h"
#include "core/json_field.h"
#include "core/util.h"

namespace posebench {

using internal::ImageName;
using internal::MaskName;
using internal::ParseModelsInfo;
using internal::ParseModelSources;
using internal::ParseSceneJsons;
using internal::PngSize;
using nlohmann::json;
namespace fs = std::filesystem;

std::vector<int> BopScene::ImageIds() const {
  std::vector<int> ids;
  for (const auto& [im_id, camera] : cameras) ids.push_back(im_id);
  return ids;
}

BopReader::BopReader(fs::path root) : root_(std::move(root)) {
  std::error_code ec;
  if (!fs::is_directory(root_, ec)) throw InputError(root_, "not a dataset folder");
}

fs::path BopReader::SceneDir(const std::string& split, int scene_id) const {
  return root_ / split / Id06(scene_id);
}

fs::path BopReader::ModelPath(int obj_id) const {
  return root_ / "models" / ("obj_" + Id06(obj_id) + ".ply");
}

std::map<int, BopModelInfo> BopReader::ReadModelsInfo() const {
  return ParseModelsInfo(root_ / "models" / "models_info.json");
}

std::vector<int> BopReader::ObjectIds() const {
  std::vector<int> ids;
  for (const auto& [obj_id, info] : ReadModelsInfo()) ids.push_back(obj_id);
  return ids;
}

Mesh BopReader::ReadModel(int obj_id) const {
  const fs::path path = ModelPath(obj_id);
  if (!fs::exists(path)) throw InputError(path, "missing");
  return ReadBopPly(path, 1.0 / kMmPerM);
}

std::map<int, BopModelSource> BopReader::ReadModelSources() const {
  const fs::path path = root_ / "posebench.json";
  if (!fs::exists(path)) return {};
  return ParseModelSources(ParseJsonFile(path), path);
}

std::string BopReader::ReadPosebenchJson() const {
  const fs::path path = root_ / "posebench.json";
  return fs::exists(path) ? ReadFileContents(path) : std::string();
}

std::vector<int> BopReader::SceneIds(const std::string& split) const {
  std::vector<int> ids;
  std::error_code ec;
  if (!fs::is_directory(root_ / split, ec)) return ids;
  for (const auto& entry : fs::directory_iterator(root_ / split, ec)) {
    if (!entry.is_directory(ec)) continue;
    const std::string name = entry.path().filename().string();
    if (name.empty() ||
        !std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::isdigit(c); }))
      continue;
    ids.push_back(std::atoi(name.c_str()));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

BopScene BopReader::ReadScene(const std::string& split, int scene_id) const {
  const fs::path dir = SceneDir(split, scene_id);
  BopScene scene = ParseSceneJsons(dir, scene_id);
  std::optional<cv::Size> dataset_size;
  bool dataset_size_read = false;
  for (auto& [im_id, camera] : scene.cameras) {
    std::optional<cv::Size> size = PngSize(dir / "rgb" / ImageName(im_id));
    if (!size) size = PngSize(dir / "depth" / ImageName(im_id));
    if (!size && fs::exists(dir / "rgb" / (Id06(im_id) + ".jpg")))
      size = ReadImage(dir / "rgb" / (Id06(im_id) + ".jpg"), cv::IMREAD_UNCHANGED).size();
    if (!size) {
      if (!dataset_size_read) {
        dataset_size_read = true;
        const fs::path camera_path = root_ / "camera.json";
        if (fs::exists(camera_path)) {
          const json content = ParseJsonFile(camera_path);
          const JsonField top(content, camera_path, "");
          dataset_size = cv::Size(top.Get("width").Int(), top.Get("height").Int());
        }
      }
      size = dataset_size;
    }
    if (!size)
      throw InputError(dir / "scene_camera.json",
                       "key '" + std::to_string(im_id) +
                           "': no rgb or depth PNG and no camera.json to give the image size");
    camera.intrinsics.width_px = size->width;
    camera.intrinsics.height_px = size->height;
  }
  return scene;
}

BopFrame BopReader::ReadFrame(const std::string& split, const BopScene& scene, int im_id,
                              const BopFrameParts& parts) const {
  const fs::path dir = SceneDir(split, scene.scene_id);
  const auto camera = scene.cameras.find(im_id);
  if (camera == scene.cameras.end())
    throw InputError(dir / "scene_camera.json", "no image " + std::to_string(im_id));
  BopFrame frame;
  frame.im_id = im_id;
  frame.rgbd.intrinsics = camera->second.intrinsics;
  frame.rgbd.cam_from_world = camera->second.cam_from_world;
  if (scene.gt.count(im_id)) frame.gt = scene.gt.at(im_id);
  if (scene.gt_info.count(im_id)) frame.gt_info = scene.gt_info.at(im_id);
  const cv::Size size(frame.rgbd.intrinsics.width_px, frame.rgbd.intrinsics.height_px);
  auto check_size = [&](const cv::Mat& image, const fs::path& path) {
    if (image.size() != size)
      throw InputError(path, "is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                 ", the frame " + std::to_string(size.width) + "x" +
                                 std::to_string(size.height));
  };
  if (parts.color) {
    fs::path path = dir / "rgb" / ImageName(im_id);
    if (!fs::exists(path)) path = dir / "rgb" / (Id06(im_id) + ".jpg");
    if (fs::exists(path)) {
      frame.rgbd.color_bgr = ReadImage(path, cv::IMREAD_COLOR);
      check_size(frame.rgbd.color_bgr, path);
    }
  }
  if (parts.depth) {
    const fs::path path = dir / "depth" / ImageName(im_id);
    if (fs::exists(path)) {
      const cv::Mat units = ReadImage(path, cv::IMREAD_ANYDEPTH);
      check_size(units, path);
      if (units.type() != CV_16UC1 && units.type() != CV_8UC1)
        throw InputError(path, "expected a 16-bit single-channel depth image");
      units.convertTo(frame.rgbd.depth_m, CV_32F, camera->second.depth_scale_mm / kMmPerM);
    }
  }
  if (parts.masks) {
    for (const auto& [folder, masks] :
         {std::pair{"mask", &frame.masks}, std::pair{"mask_visib", &frame.masks_visib}}) {
      for (size_t gt_id = 0; gt_id < frame.gt.size(); ++gt_id) {
        const fs::path path = dir / folder / MaskName(im_id, int(gt_id));
        if (!fs::exists(path)) {
          if (gt_id == 0) break;  // this dataset has no such masks
          throw InputError(path, "missing (the other masks of the image exist)");
        }
        cv::Mat mask = ReadImage(path, cv::IMREAD_GRAYSCALE);
        check_size(mask, path);
        masks->push_back(mask);
      }
    }
  }
  return frame;
}

}  // namespace posebench
