#include "pipelines/recognize/dataset_frames.h"

#include <cstdio>
#include <cstdlib>

#include "core/error.h"
#include "core/output_folder.h"
#include "core/util.h"

namespace posebench::pipelines {
namespace fs = std::filesystem;

fs::path DefaultVocabularyPath() {
  if (const char* env = std::getenv("POSEBENCH_VOCABULARY")) return env;
  return POSEBENCH_DEFAULT_VOCABULARY;
}

namespace internal {

std::string Format(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

Pose CamFromWorldOrThrow(const BopReader& reader, const std::string& split, int scene_id, int im_id,
                         const BopFrame& frame, const std::string& advice) {
  if (!frame.rgbd.cam_from_world)
    throw InputError(reader.SceneDir(split, scene_id) / "scene_camera.json",
                     "image " + std::to_string(im_id) +
                         " has no camera pose (cam_R_w2c, cam_t_w2c); a scene model needs them" +
                         advice);
  return *frame.rgbd.cam_from_world;
}

std::vector<ObjectFrame> FramesOfObject(const std::map<int, BopScene>& scenes, int obj_id) {
  std::vector<ObjectFrame> frames;
  for (const auto& [scene_id, scene] : scenes) {
    for (int im_id : scene.ImageIds()) {
      const auto gt = scene.gt.find(im_id);
      if (gt == scene.gt.end()) continue;
      for (int g = 0; g < int(gt->second.size()); ++g) {
        if (gt->second[std::size_t(g)].obj_id == obj_id) {
          frames.push_back({scene_id, im_id, g});
          break;
        }
      }
    }
  }
  return frames;
}

std::map<int, BopScene> ReadScenes(const BopReader& reader, const std::string& split) {
  std::map<int, BopScene> scenes;
  for (int scene_id : reader.SceneIds(split)) scenes[scene_id] = reader.ReadScene(split, scene_id);
  return scenes;
}

const RgbdFrame& RecognizerInput(const BopReader& reader, const std::string& split,
                                 const BopFrame& frame, int scene_id) {
  const fs::path scene_dir = reader.SceneDir(split, scene_id);
  const std::string name = Id06(frame.im_id) + ".png";
  if (frame.rgbd.depth_m.empty())
    throw InputError(scene_dir / "depth" / name, "missing: the recognizer needs depth images");
  if (frame.rgbd.color_bgr.empty())
    throw InputError(scene_dir / "rgb" / name, "missing: the recognizer needs color images");
  return frame.rgbd;
}

std::string ObjectName(const std::map<int, BopModelSource>& sources, int obj_id) {
  const auto source = sources.find(obj_id);
  if (source != sources.end() && !source->second.source.empty())
    return fs::path(source->second.source).stem().string();
  return "obj_" + Id06(obj_id);
}

void CheckModelsFolder(const fs::path& out_dir, bool overwrite) {
  if (out_dir.empty()) throw InputError("--out: no models folder given");
  if (::posebench::CheckOutputFolder(out_dir) && !overwrite)
    throw InputError(out_dir, "is not empty (use --overwrite to replace the models in it)");
}

}  // namespace internal
}  // namespace posebench::pipelines
