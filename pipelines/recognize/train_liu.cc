// `train --method liu` (issue 23): seed 003's encoder and one database per object from the
// dataset's turntable views (recognizer/liu/liu.h), with a models.json.
#include <chrono>
#include <map>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/util.h"
#include "pipelines/recognize/dataset_frames.h"
#include "pipelines/recognize/methods.h"
#include "recognizer/liu/liu.h"

namespace posebench::pipelines::internal {
namespace fs = std::filesystem;
using json = nlohmann::json;

TrainSummary RunTrainLiu(const TrainOptions& options, std::ostream* log) {
  CheckModelsFolder(options.out_dir, options.overwrite);
  const auto start = std::chrono::steady_clock::now();
  recognizer::LiuTrainOptions liu = options.liu;
  liu.threads = options.threads;
  liu.Check();
  const BopReader reader(options.data_dir);
  const std::map<int, BopScene> scenes = ReadScenes(reader, options.split);
  if (scenes.empty())
    throw InputError(reader.root() / options.split, "no scenes in split '" + options.split + "'");
  const std::vector<int> obj_ids = options.obj_ids.empty() ? reader.ObjectIds() : options.obj_ids;
  if (obj_ids.empty()) throw InputError(reader.root() / "models", "no objects in models_info.json");
  const std::map<int, BopModelSource> sources = reader.ReadModelSources();
  std::map<int, std::vector<Pose>> perturbed;
  if (options.use_noisy_poses) perturbed = ReadPerturbedTrajectories(reader);
  const std::vector<std::vector<ObjectFrame>> frames_by_object =
      FramesOfObjects(reader, options.split, scenes, obj_ids);
  std::vector<Mesh> meshes;
  for (const int obj_id : obj_ids) meshes.push_back(reader.ReadModel(obj_id));
  std::vector<recognizer::LiuTrainObject> objects;
  for (std::size_t o = 0; o < obj_ids.size(); ++o) {
    recognizer::LiuTrainObject object;
    object.obj_id = obj_ids[o];
    object.name = ObjectName(sources, obj_ids[o]);
    object.mesh = &meshes[o];
    object.view_count = frames_by_object[o].size();
    object.view = [&, o](std::size_t index) {
      const ObjectFrame& ref = frames_by_object[o][index];
      return ReadTrainingView(reader, options.split, scenes.at(ref.scene_id), ref,
                              options.use_noisy_poses ? &perturbed : nullptr, "liu");
    };
    objects.push_back(std::move(object));
  }
  recognizer::LiuTrainStats stats;
  const recognizer::LiuModelSet set = recognizer::TrainLiuModels(objects, liu, &stats);

  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (ec) throw InputError(options.out_dir, "cannot create the models folder: " + ec.message());
  recognizer::SaveLiuModels(set, options.out_dir);
  json manifest = {{"method", "liu"},
                   {"data", options.data_dir.string()},
                   {"split", options.split},
                   {"noisy_poses", options.use_noisy_poses},
                   {"config", liu.config},
                   {"radius_m", set.sampling.radius_m},
                   {"radius_fraction", liu.radius_m > 0 ? 0.0 : liu.radius_fraction},
                   {"points_per_sphere", liu.points_per_sphere},
                   {"keypoints_per_view", liu.keypoints_per_view},
                   {"max_views", liu.max_views},
                   {"inplane_turns", liu.inplane_turns},
                   {"epochs", liu.epochs},
                   {"seed", liu.seed},
                   {"training_spheres", stats.training_spheres},
                   {"loss",
                    {{"initial", stats.initial_loss},
                     {"epochs", stats.epoch_loss},
                     {"final", stats.final_loss}}},
                   {"objects", json::array()}};
  TrainSummary summary;
  for (const recognizer::LiuObject& object : set.objects) {
    const fs::path path = recognizer::LiuModelPath(options.out_dir, object.obj_id);
    manifest["objects"].push_back({{"obj_id", object.obj_id},
                                   {"name", object.name},
                                   {"views", object.views},
                                   {"entries", object.descriptors.rows},
                                   {"search_radius", object.search_radius},
                                   {"bytes", fs::file_size(path)}});
    summary.frames += object.views;
    if (log)
      *log << "obj " << object.obj_id << " " << object.name << ": " << object.views << " views, "
           << object.descriptors.rows << " entries, search radius "
           << Format("%.3f", object.search_radius) << ", "
           << Format("%.1f", double(fs::file_size(path)) / 1048576.0) << " MiB\n";
  }
  WriteFileAtomically(options.out_dir / "models.json", manifest.dump(2) + "\n");
  summary.objects = int(set.objects.size());
  summary.seconds = SecondsSince(start);
  if (log)
    *log << "trained the liu encoder (" << liu.config
         << ", r = " << Format("%.1f", 1000.0 * set.sampling.radius_m) << " mm) on "
         << stats.training_spheres << " spheres, loss " << Format("%.4f", stats.initial_loss)
         << " -> " << Format("%.4f", stats.final_loss) << " (" << Format("%.1f", stats.training_s)
         << " s; spheres " << Format("%.1f", stats.spheres_s) << " s, database "
         << Format("%.1f", stats.database_s) << " s); " << summary.objects << " liu models from "
         << summary.frames << " views in " << Format("%.1f", summary.seconds) << " s; models in "
         << options.out_dir.string() << "\n";
  return summary;
}

}  // namespace posebench::pipelines::internal
