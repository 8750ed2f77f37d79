#include "pipelines/recognize/train.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/json_field.h"
#include "core/output_folder.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/util.h"
#include "pipelines/recognize/dataset_frames.h"
#include "pipelines/recognize/methods.h"
#include "recognizer/recognizer.h"

namespace posebench::pipelines {
namespace fs = std::filesystem;
using json = nlohmann::json;
using internal::CheckModelsFolder;
using internal::Format;
using internal::FramesOfObjects;
using internal::ObjectFrame;
using internal::ObjectName;
using internal::ReadPerturbedTrajectories;
using internal::ReadScenes;
using internal::ReadTrainingView;
using internal::SecondsSince;
using recognizer::CalibrationScene;
using recognizer::FrameWords;
using recognizer::ObjectModel;
using recognizer::RecognizerOptions;

namespace {

// posebench.json's pose of each turntable scene ("placement/rest" or "placement/orientation");
// empty when the dataset is not a posebench turntable (every object then counts as trained in one
// pose).
std::map<int, std::string> ReadScenePoses(const BopReader& reader) {
  std::map<int, std::string> out;
  const std::string text = reader.ReadPosebenchJson();
  if (text.empty()) return out;
  const json document = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!document.is_object() || !document.contains("trajectories") ||
      !document["trajectories"].is_object())
    return out;
  for (const auto& [key, value] : document["trajectories"].items()) {
    if (!value.is_object()) continue;
    std::string pose = value.contains("placement") ? value["placement"].dump() : "";
    if (value.contains("rest")) pose += "/" + value["rest"].dump();
    if (value.contains("orientation")) pose += "/" + value["orientation"].dump();
    out[std::atoi(key.c_str())] = pose;
  }
  return out;
}

// The calibration's options with the training's threads and the method's default scene count.
FitCalibrationOptions WithThreads(const TrainOptions& options) {
  FitCalibrationOptions out = options.fit_calibration;
  out.threads = options.threads;
  if (out.scenes < 0)
    out.scenes = options.method == "ppf" ? 0 : FitCalibrationOptions::kDefaultScenes;
  return out;
}

// The first --liu-* flag whose setting differs from the default, or nullptr.
const char* LiuSettingsGiven(const recognizer::LiuTrainOptions& liu) {
  const recognizer::LiuTrainOptions d;
  if (liu.config != d.config) return "--liu-config";
  if (liu.radius_fraction != d.radius_fraction) return "--liu-radius-fraction";
  if (liu.max_views != d.max_views) return "--liu-views";
  if (liu.inplane_turns != d.inplane_turns) return "--liu-inplane";
  if (liu.epochs != d.epochs) return "--liu-epochs";
  if (liu.keypoints_per_view != d.keypoints_per_view) return "--liu-keypoints";
  if (liu.points_per_sphere != d.points_per_sphere) return "--liu-points";
  if (liu.train_spheres_per_object != d.train_spheres_per_object) return "--liu-train-spheres";
  if (liu.seed != d.seed) return "--seed";
  return nullptr;
}

}  // namespace

void TrainOptions::Check() const {
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (!IsMethodName(method)) {
    std::string names;
    for (const std::string& name : MethodNames()) names += (names.empty() ? "" : ", ") + name;
    throw InputError("--method: must be one of " + names + ", got '" + method + "'");
  }
  if (calibration_every < 2) throw InputError("--calibration-every: must be at least 2");
  if (calibration_views < 1) throw InputError("--calibration-views: must be at least 1");
  if (threads < 0) throw InputError("--threads: must be >= 0");
  if (max_model_kib < 0) throw InputError("--max-model-kib: must be >= 0 (0 = no limit)");
  fit_calibration.Check();
  if (tang_geometry != "reconstructed" && tang_geometry != "exact")
    throw InputError("--tang-geometry: must be reconstructed or exact, got '" + tang_geometry +
                     "'");
  if (method != "tang" && tang_geometry != "reconstructed")
    throw InputError("--tang-geometry: a setting of tang models only");
  if (method != "liu" && LiuSettingsGiven(liu))
    throw InputError(LiuSettingsGiven(liu) + std::string(": a setting of liu models only"));
  if (method == "liu" && (global_features || shape_keypoints))
    throw InputError(std::string(global_features ? "--global-features" : "--shape-keypoints") +
                     ": a setting of the MoG methods (mopg, mog6d)");
  if (method == "liu" && !add_to.empty())
    throw InputError("--add-to: liu models share one encoder (train them to a new folder)");
  if (method == "liu") liu.Check();
  if (method == "tang" && (global_features || shape_keypoints))
    throw InputError(std::string(global_features ? "--global-features" : "--shape-keypoints") +
                     ": a setting of the MoG methods (mopg, mog6d)");
  if (method == "tang" && !add_to.empty())
    throw InputError("--add-to: tang models are trained per object (train them to a new folder)");
  // ppf models are made from the meshes: a keypoint setting would be ignored, so it is refused.
  if (method == "ppf" && (global_features || shape_keypoints))
    throw InputError(std::string(global_features ? "--global-features" : "--shape-keypoints") +
                     ": a setting of the MoG methods (mopg, mog6d); ppf models come from the "
                     "meshes");
}

namespace {

// train --add-to: the folder the new objects join.
struct BaseFolder {
  recognizer::ModelSet set;
  json manifest;
  double kappa = 0;
};

// The folder's models, record and kappa; `options` gets its settings.
BaseFolder ReadBaseFolder(TrainOptions* options) {
  const fs::path& dir = options->add_to;
  BaseFolder base;
  const std::string method = MethodOfModels(dir);
  if (method == "ppf")
    throw InputError(dir, "--add-to: a ppf folder (ppf models are made from meshes: train them)");
  if (method == "liu")
    throw InputError(dir,
                     "--add-to: a liu folder (its objects share one encoder: train them to a "
                     "new folder)");
  if (method == "tang")
    throw InputError(dir,
                     "--add-to: a tang folder (tang models do not take new objects: train "
                     "them to a new folder)");
  const fs::path manifest_path = dir / "models.json";
  base.manifest = json::parse(ReadFileContents(manifest_path), nullptr, false);
  const JsonField root(base.manifest, manifest_path, "");
  options->method = method;
  options->word_ratio = root.Get("word_ratio").Number();
  options->sift_contrast_threshold = root.Get("sift_contrast").Number();
  options->min_votes = root.Get("min_votes").Number();
  options->max_model_kib = int(root.Get("max_model_kib").Number());
  options->global_features = root.Has("global_features") && root.Get("global_features").Bool();
  options->shape_keypoints = root.Has("shape_keypoints") && root.Get("shape_keypoints").Bool();
  base.kappa = root.Get("kappa").Number();
  if (!(base.kappa > 0))
    throw InputError(manifest_path, "kappa: the folder's models are not calibrated");
  options->vocabulary = recognizer::VocabularyPathIn(dir);
  base.set = recognizer::LoadModelSet(dir);
  return base;
}

}  // namespace

fs::path TrainingVocabularyPath(const TrainOptions& options) {
  return options.vocabulary.empty() ? DefaultVocabularyPath() : options.vocabulary;
}

recognizer::Vocabulary LoadTrainingVocabulary(const TrainOptions& options) {
  const fs::path path = TrainingVocabularyPath(options);
  recognizer::Vocabulary vocabulary = recognizer::Vocabulary::Load(path);
  if (vocabulary.descriptor_size() != recognizer::kSiftDescriptorSize)
    throw InputError(path, "its words have " + std::to_string(vocabulary.descriptor_size()) +
                               " numbers, SIFT descriptors " +
                               std::to_string(recognizer::kSiftDescriptorSize));
  return vocabulary;
}

RecognizerOptions TrainingRecognizerOptions(const TrainOptions& options) {
  RecognizerOptions recognizer_options;
  recognizer_options.kind = *recognizer::ParseMixtureKind(options.method);
  recognizer_options.max_word_ratio = options.word_ratio;
  recognizer_options.keypoints.sift_contrast_threshold = options.sift_contrast_threshold;
  recognizer_options.min_model_votes = options.min_votes;
  recognizer_options.global_features = options.global_features;
  recognizer_options.shape_keypoints = options.shape_keypoints;
  recognizer_options.threads = options.threads;
  recognizer_options.Check();
  return recognizer_options;
}

MogTraining TrainMogModels(const std::vector<MogTrainingObject>& objects,
                           const TrainingViewSource& view, const ModelMeshSource& model_mesh,
                           const recognizer::Vocabulary& vocabulary,
                           const RecognizerOptions& recognizer_options, const TrainOptions& options,
                           std::optional<double> base_kappa) {
  MogTraining out;
  TrainSummary& summary = out.summary;
  std::int64_t total_frames = 0;
  for (const MogTrainingObject& object : objects) total_frames += std::int64_t(object.views);
  const auto start = std::chrono::steady_clock::now();
  ProgressBar progress(total_frames, "frames", options.quiet);
  std::int64_t done = 0;
  std::vector<ObjectModel>& models = out.models;
  std::vector<CalibrationScene> calibration;
  const int threads = ResolveThreadCount(options.threads);
  for (std::size_t o = 0; o < objects.size(); ++o) {
    const MogTrainingObject& object = objects[o];
    recognizer::ObjectModelBuilder builder(object.obj_id, object.name, vocabulary,
                                           recognizer_options);
    // Frames are described in parallel batches and integrated in order (the output does not
    // depend on the thread count).
    const int batch = 2 * threads;
    for (std::size_t first = 0; first < object.views; first += std::size_t(batch)) {
      const int count = int(std::min<std::size_t>(std::size_t(batch), object.views - first));
      struct Described {
        FrameWords words;
        Pose cam_from_model;
        cv::Mat depth_m, mask;
        CameraIntrinsics intrinsics;
      };
      std::vector<Described> described(static_cast<std::size_t>(count));
      ParallelFor(count, threads, [&](int k) {
        const TrainingView v = view(o, first + std::size_t(k));
        Described& d = described[std::size_t(k)];
        d.mask = v.mask;
        d.cam_from_model = v.cam_from_model;
        d.words = recognizer::DescribeFrame(v.rgbd, vocabulary, recognizer_options, d.mask);
        d.depth_m = v.rgbd.depth_m;
        d.intrinsics = v.rgbd.intrinsics;
      });
      for (int k = 0; k < count; ++k) {
        Described& d = described[std::size_t(k)];
        const std::size_t index = first + std::size_t(k);
        if (!base_kappa &&
            int(index % std::size_t(options.calibration_every)) == options.calibration_every / 2) {
          // Consecutive held-out frames of one object form a calibration scene.
          if (calibration.empty() || calibration.back().model_index != int(models.size()) ||
              int(calibration.back().views.size()) >= options.calibration_views)
            calibration.push_back({int(models.size()), {}, {}});
          calibration.back().views.push_back(std::move(d.words));
          calibration.back().cam_from_model.push_back(d.cam_from_model);
          ++summary.calibration_frames;
        } else {
          builder.AddView(d.words, d.cam_from_model, d.depth_m, d.mask, d.intrinsics);
          ++summary.frames;
          const recognizer::FrameFeatures& f = d.words.features;
          summary.detected += f.detected;
          summary.dropped_no_depth += f.dropped_no_depth;
          summary.dropped_grazing += f.dropped_grazing;
          summary.dropped_edge += f.dropped_edge;
          const int voting = d.words.VotingKeypoints();
          summary.votes += voting;
          summary.ambiguous += int(f.keypoints.size()) - voting;
          summary.shape_votes += f.shape_keypoints;
        }
      }
      done += count;
      progress.Update(done);
    }
    models.push_back(builder.Finish());
    models.back().training_poses = object.training_poses;
    const Mesh mesh = model_mesh(o);
    models.back().surface =
        recognizer::SampleSurface(mesh, recognizer::DefaultSurfaceSpacingM(mesh.DiameterM()));
    // The extent from the mesh: the observed points' box also holds the mixed depth pixels of
    // the mask's border, which lie far behind the object (a 0.1 m can measured 0.6 m).
    models.back().extent_m = double(mesh.BoundingBox().sizes().maxCoeff());
    out.dropped_for_size.push_back(recognizer::LimitModelBytes(
        &models.back(), std::size_t(std::max(0, options.max_model_kib)) * 1024));
  }
  progress.Finish();
  summary.seconds = SecondsSince(start);
  summary.objects = int(models.size());

  const auto calibration_start = std::chrono::steady_clock::now();
  if (base_kappa) {
    // The folder's threshold scale (alpha = kappa * complexity, seed 000 sec. 2.3).
    out.calibrated.kappa = *base_kappa;
    for (ObjectModel& model : models) model.alpha = *base_kappa * model.ComponentCount();
  } else {
    out.calibrated = recognizer::CalibrateThresholds(&models, calibration, recognizer_options);
  }
  out.calibration_scenes = int(calibration.size());
  summary.calibration_seconds = SecondsSince(calibration_start);
  return out;
}

TrainSummary RunTrain(const TrainOptions& given, std::ostream* log) {
  given.Check();
  if (given.method == "tang") return internal::RunTrainTang(given, log);
  if (given.method == "liu") {
    const TrainSummary summary = internal::RunTrainLiu(given, log);
    CalibrateFitInClutter(given.data_dir, given.out_dir, WithThreads(given), log);
    return summary;
  }
  if (given.method == "ppf" && given.add_to.empty()) {
    const TrainSummary summary = internal::RunTrainPpf(given, log);
    CalibrateFitInClutter(given.data_dir, given.out_dir, WithThreads(given), log);
    return summary;
  }
  TrainOptions options = given;
  std::optional<BaseFolder> base;
  if (!options.add_to.empty()) {
    std::error_code ec;
    if (fs::exists(options.out_dir, ec) && fs::equivalent(options.out_dir, options.add_to, ec))
      throw InputError("--out: must be another folder than --add-to");
    base = ReadBaseFolder(&options);
  }
  CheckModelsFolder(options.out_dir, options.overwrite);
  const BopReader reader(options.data_dir);
  const fs::path vocabulary_path = TrainingVocabularyPath(options);
  const recognizer::Vocabulary vocabulary = LoadTrainingVocabulary(options);
  const RecognizerOptions recognizer_options = TrainingRecognizerOptions(options);

  const std::map<int, BopScene> scenes = ReadScenes(reader, options.split);
  if (scenes.empty())
    throw InputError(reader.root() / options.split, "no scenes in split '" + options.split + "'");
  std::vector<int> obj_ids = options.obj_ids.empty() ? reader.ObjectIds() : options.obj_ids;
  if (base)
    for (int obj_id : obj_ids)
      for (const ObjectModel& model : base->set.models)
        if (model.obj_id == obj_id)
          throw InputError(options.add_to,
                           "--add-to: already holds obj_id " + std::to_string(obj_id) +
                               " (choose others with --objects; recognize --learn improves a "
                               "model)");
  const std::map<int, BopModelSource> sources = reader.ReadModelSources();
  const std::map<int, std::string> scene_poses = ReadScenePoses(reader);
  std::map<int, std::vector<Pose>> perturbed;
  if (options.use_noisy_poses) perturbed = ReadPerturbedTrajectories(reader);

  const std::vector<std::vector<ObjectFrame>> frames_by_object =
      FramesOfObjects(reader, options.split, scenes, obj_ids);

  std::vector<MogTrainingObject> objects;
  for (std::size_t o = 0; o < obj_ids.size(); ++o) {
    const int obj_id = obj_ids[o];
    std::set<std::string> poses;
    for (const ObjectFrame& ref : frames_by_object[o]) {
      const auto pose = scene_poses.find(ref.scene_id);
      poses.insert(pose == scene_poses.end() ? std::string() : pose->second);
    }
    objects.push_back({obj_id, ObjectName(sources, obj_id), frames_by_object[o].size(),
                       std::max<int>(1, int(poses.size()))});
  }
  auto view = [&](std::size_t o, std::size_t index) {
    const ObjectFrame& ref = frames_by_object[o][index];
    return ReadTrainingView(reader, options.split, scenes.at(ref.scene_id), ref,
                            options.use_noisy_poses ? &perturbed : nullptr, "training");
  };
  // The verification's surface, from the dataset's model (BOP: models/ holds every object).
  auto model_mesh = [&](std::size_t o) { return reader.ReadModel(obj_ids[o]); };
  std::optional<double> base_kappa;
  if (base) base_kappa = base->kappa;
  MogTraining trained = TrainMogModels(objects, view, model_mesh, vocabulary, recognizer_options,
                                       options, base_kappa);
  TrainSummary& summary = trained.summary;
  std::vector<ObjectModel>& models = trained.models;
  const std::vector<int>& dropped_for_size = trained.dropped_for_size;
  const recognizer::CalibrationSummary& calibrated = trained.calibrated;

  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (ec) throw InputError(options.out_dir, "cannot create the models folder: " + ec.message());
  vocabulary.Save(recognizer::VocabularyPathIn(options.out_dir));
  json manifest;
  json added;  // with base: the record of this addition
  if (base) {
    // The folder's models and record, the new objects appended. Copied, not re-encoded: loading
    // normalizes the quaternions, so a re-save is not byte-identical.
    manifest = base->manifest;
    added = {{"data", options.data_dir.string()},
             {"split", options.split},
             {"noisy_poses", options.use_noisy_poses},
             {"obj_ids", json::array()}};
    for (const ObjectModel& model : base->set.models) {
      fs::copy_file(recognizer::ObjectModelPath(options.add_to, model.obj_id),
                    recognizer::ObjectModelPath(options.out_dir, model.obj_id),
                    fs::copy_options::overwrite_existing, ec);
      if (ec) throw InputError(options.out_dir, "cannot copy the folder's models: " + ec.message());
    }
  } else {
    manifest = {{"method", options.method},
                {"data", options.data_dir.string()},
                {"split", options.split},
                {"noisy_poses", options.use_noisy_poses},
                {"word_ratio", options.word_ratio},
                {"sift_contrast", options.sift_contrast_threshold},
                {"min_votes", options.min_votes},
                {"max_model_kib", options.max_model_kib},
                {"global_features", options.global_features},
                {"shape_keypoints", options.shape_keypoints},
                {"vocabulary", vocabulary_path.string()},
                {"vocabulary_provenance", vocabulary.provenance()},
                {"kappa", calibrated.kappa},
                {"calibration",
                 {{"scenes", trained.calibration_scenes},
                  {"frames", summary.calibration_frames},
                  {"true_scores", calibrated.true_scores},
                  {"false_scores", calibrated.false_scores},
                  {"true_q10", calibrated.true_q10},
                  {"false_q99", calibrated.false_q99},
                  {"train_true_positive_rate", calibrated.train_true_positive_rate},
                  {"train_false_positive_rate", calibrated.train_false_positive_rate}}},
                {"objects", json::array()}};
  }
  for (std::size_t m = 0; m < models.size(); ++m) {
    const ObjectModel& model = models[m];
    const fs::path model_path = recognizer::ObjectModelPath(options.out_dir, model.obj_id);
    recognizer::SaveObjectModel(model, model_path);
    const std::size_t bytes = fs::file_size(model_path);  // the file just written, not re-encoded
    manifest["objects"].push_back({{"obj_id", model.obj_id},
                                   {"name", model.name},
                                   {"frames", model.training_frames},
                                   {"poses", model.training_poses},
                                   {"votes", model.training_votes},
                                   {"components", model.ComponentCount()},
                                   {"words", model.NonEmptyWords()},
                                   {"alpha", model.alpha},
                                   {"dropped_for_size", dropped_for_size[m]},
                                   {"bytes", bytes}});
    if (base) added["obj_ids"].push_back(model.obj_id);
    if (log)
      *log << "obj " << model.obj_id << " " << model.name << ": " << model.training_frames
           << " frames, " << model.training_votes << " votes, " << model.ComponentCount()
           << " components in " << model.NonEmptyWords() << " words, "
           << Format("%.1f", double(bytes) / 1024.0) << " KiB\n";
  }
  if (base) {
    if (!manifest.contains("added")) manifest["added"] = json::array();
    manifest["added"].push_back(std::move(added));
    WriteFileAtomically(options.out_dir / "models.json", manifest.dump(2) + "\n");
    if (log)
      *log << "added " << models.size() << " " << options.method << " models to the "
           << base->set.models.size() << " of " << options.add_to.string() << " from "
           << summary.frames << " frames in " << Format("%.1f", summary.seconds)
           << " s; thresholds from its kappa " << Format("%.4g", base->kappa) << "; models in "
           << options.out_dir.string() << "\n";
    return summary;
  }
  WriteFileAtomically(options.out_dir / "models.json", manifest.dump(2) + "\n");
  CalibrateFitInClutter(options.data_dir, options.out_dir, WithThreads(options), log);
  if (log)
    *log << "keypoints per training frame: "
         << Format("%.1f", double(summary.detected) / std::max(1, summary.frames))
         << " SIFT in the mask, dropped "
         << Format("%.1f", double(summary.dropped_no_depth) / std::max(1, summary.frames))
         << " without depth, "
         << Format("%.1f", double(summary.dropped_grazing) / std::max(1, summary.frames))
         << " grazing, "
         << Format("%.1f", double(summary.dropped_edge) / std::max(1, summary.frames))
         << " on depth edges, "
         << Format("%.1f", double(summary.ambiguous) / std::max(1, summary.frames))
         << " ambiguous words; "
         << Format("%.1f", double(summary.votes) / std::max(1, summary.frames)) << " votes"
         << (summary.shape_votes > 0
                 ? " (" +
                       Format("%.1f", double(summary.shape_votes) / std::max(1, summary.frames)) +
                       " from shape)"
                 : std::string())
         << "\n";
  if (log)
    *log << "trained " << summary.objects << " " << options.method << " models from "
         << summary.frames << " frames in " << Format("%.1f", summary.seconds) << " s ("
         << Format("%.1f", summary.FramesPerSecond()) << " frames/s); calibrated on "
         << summary.calibration_frames << " held-out frames in "
         << Format("%.1f", summary.calibration_seconds) << " s: kappa "
         << Format("%.4g", calibrated.kappa) << ", training TPR "
         << Format("%.2f", calibrated.train_true_positive_rate) << ", FPR "
         << Format("%.2f", calibrated.train_false_positive_rate) << "; models in "
         << options.out_dir.string() << "\n";
  return summary;
}

std::unique_ptr<recognizer::Method> TrainMogMethod(const std::vector<MemoryTrainingObject>& objects,
                                                   const TrainOptions& options,
                                                   const RecognizeOptions& recognize,
                                                   TrainSummary* summary) {
  if (options.method != "mopg" && options.method != "mog6d")
    throw InputError("method: '" + options.method + "' is not a MoG method (mopg, mog6d)");
  if (objects.empty()) throw InputError("no objects to train");
  if (options.calibration_every < 2) throw InputError("calibration_every: must be >= 2");
  if (options.calibration_views < 1) throw InputError("calibration_views: must be >= 1");
  std::vector<MogTrainingObject> inputs;
  for (const MemoryTrainingObject& object : objects) {
    if (object.views.empty())
      throw InputError("obj_id " + std::to_string(object.obj_id) + ": no training view");
    inputs.push_back({object.obj_id, object.name, object.views.size(), 1});
  }
  const recognizer::Vocabulary vocabulary = LoadTrainingVocabulary(options);
  const RecognizerOptions recognizer_options = TrainingRecognizerOptions(options);
  MogTraining trained = TrainMogModels(
      inputs, [&](std::size_t o, std::size_t i) { return objects[o].views[i]; },
      [&](std::size_t o) { return *objects[o].mesh_in_model; }, vocabulary, recognizer_options,
      options, std::nullopt);
  if (summary) *summary = trained.summary;
  return MakeMogMethodFor(vocabulary, std::move(trained.models), recognize);
}

}  // namespace posebench::pipelines
