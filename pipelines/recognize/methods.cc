#include "pipelines/recognize/methods.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/util.h"
#include "pipelines/recognize/dataset_frames.h"
#include "pipelines/recognize/fit_calibration.h"
#include "recognizer/liu/liu.h"
#include "recognizer/ppf/ppf.h"
#include "recognizer/recognizer.h"
#include "recognizer/tang/tang.h"

namespace posebench::pipelines {
namespace fs = std::filesystem;
using json = nlohmann::json;

const std::vector<std::string>& MethodNames() {
  static const std::vector<std::string> names = {"mopg", "mog6d", "ppf", "tang", "liu"};
  return names;
}

bool IsMethodName(const std::string& name) {
  const std::vector<std::string>& names = MethodNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::string MethodOfModels(const fs::path& models_dir) {
  const fs::path path = models_dir / "models.json";
  std::error_code ec;
  if (!fs::is_directory(models_dir, ec))
    throw InputError(models_dir, "not a models folder (posebench train --out writes one)");
  if (!fs::exists(path, ec))
    throw InputError(path, "missing: a models folder names its method here (posebench train)");
  const json manifest = json::parse(ReadFileContents(path), nullptr, /*allow_exceptions=*/false);
  if (!manifest.is_object()) throw InputError(path, "not a JSON object");
  if (!manifest.contains("method") || !manifest["method"].is_string())
    throw InputError(path, "method: missing or not a string");
  const std::string method = manifest["method"].get<std::string>();
  if (!IsMethodName(method)) throw InputError(path, "method: unknown method '" + method + "'");
  return method;
}

namespace {

template <typename Model>
std::vector<Model> ChooseModels(std::vector<Model> models, const std::vector<int>& obj_ids,
                                const fs::path& models_dir) {
  if (obj_ids.empty()) return models;
  std::vector<Model> chosen;
  for (int obj_id : obj_ids) {
    const auto it = std::find_if(models.begin(), models.end(),
                                 [&](const Model& m) { return m.obj_id == obj_id; });
    if (it == models.end())
      throw InputError("--objects: no model of obj_id " + std::to_string(obj_id) + " in " +
                       models_dir.string());
    chosen.push_back(std::move(*it));
  }
  return chosen;
}

// The liu flags given to another method's folder: refused, naming the flag.
void RefuseLiuFlags(const RecognizeOptions& options) {
  if (options.liu_keypoints > 0) throw InputError("--liu-keypoints: a setting of liu models only");
  if (!options.liu_sampling.empty())
    throw InputError("--liu-sampling: a setting of liu models only");
  if (options.liu_frames > 0) throw InputError("--liu-frames: a setting of liu models only");
}

std::unique_ptr<recognizer::Method> LoadMog(const RecognizeOptions& options) {
  RefuseLiuFlags(options);
  recognizer::ModelSet set = recognizer::LoadModelSet(options.models_dir);
  set.models = ChooseModels(std::move(set.models), options.obj_ids, options.models_dir);
  return MakeMogMethodFor(std::move(set.vocabulary), std::move(set.models), options);
}

std::unique_ptr<recognizer::Method> LoadPpf(const RecognizeOptions& options) {
  RefuseLiuFlags(options);
  std::vector<recognizer::PpfModel> models = ChooseModels(
      recognizer::LoadPpfModels(options.models_dir), options.obj_ids, options.models_dir);
  // The MoG recognizer's own settings have no meaning here: say so rather than ignore them.
  if (!options.verify) throw InputError("--no-verify: ppf detections are always verified");
  if (options.verify_starts >= 0) throw InputError("--verify-starts: not a setting of ppf");
  if (options.min_mode_score >= 0) throw InputError("--min-mode-score: not a setting of ppf");
  if (options.max_hypotheses > 0) throw InputError("--max-hypotheses: not a setting of ppf");
  if (options.min_score != 1.0) throw InputError("--min-score: not a setting of ppf");
  if (options.learn) throw InputError("--learn: ppf models do not learn (mopg and mog6d do)");
  recognizer::PpfOptions o;
  o.threads = options.threads;
  if (options.min_fit >= 0) o.selection.min_fit = options.min_fit;
  if (options.verify_modes > 0) o.verify_hypotheses = options.verify_modes;
  if (options.verify_per_place >= 0) o.hypotheses_per_place = options.verify_per_place;
  if (options.ppf_frames > 0) o.frames = options.ppf_frames;
  // A models folder is trained for one table layout: the recognizer uses it.
  for (const recognizer::PpfModel& model : models)
    if (model.angle_bins != models.front().angle_bins)
      throw InputError(recognizer::PpfModelPath(options.models_dir, model.obj_id),
                       "trained with another angle step than the folder's other models");
  o.angle_bins = models.front().angle_bins;
  o.Check();
  return recognizer::MakePpfMethod(std::move(models), o);
}

std::unique_ptr<recognizer::Method> LoadTang(const RecognizeOptions& options) {
  RefuseLiuFlags(options);
  std::vector<recognizer::TangModel> models = ChooseModels(
      recognizer::LoadTangModels(options.models_dir), options.obj_ids, options.models_dir);
  // The other methods' settings have no meaning here: say so rather than ignore them.
  if (!options.verify)
    throw InputError("--no-verify: tang hypotheses are always verified (by their matches)");
  if (options.min_fit >= 0) throw InputError("--min-fit: not a setting of tang");
  if (options.verify_starts >= 0) throw InputError("--verify-starts: not a setting of tang");
  if (options.min_mode_score >= 0) throw InputError("--min-mode-score: not a setting of tang");
  if (options.max_hypotheses > 0) throw InputError("--max-hypotheses: not a setting of tang");
  if (options.verify_modes > 0) throw InputError("--verify-modes: not a setting of tang");
  if (options.verify_per_place >= 0) throw InputError("--verify-per-place: not a setting of tang");
  if (options.min_score != 1.0) throw InputError("--min-score: not a setting of tang");
  if (options.ppf_frames > 0) throw InputError("--ppf-frames: a setting of ppf models only");
  if (options.learn) throw InputError("--learn: tang models do not learn (mopg and mog6d do)");
  recognizer::TangOptions o;
  o.threads = options.threads;
  // SIFT as the models were trained with.
  const fs::path manifest_path = options.models_dir / "models.json";
  const json manifest = json::parse(ReadFileContents(manifest_path), nullptr, false);
  if (manifest.is_object() && manifest.contains("sift_contrast")) {
    if (!manifest["sift_contrast"].is_number() || !(manifest["sift_contrast"].get<double>() > 0))
      throw InputError(manifest_path, "sift_contrast: must be a positive number");
    o.sift.sift_contrast_threshold = manifest["sift_contrast"].get<double>();
  }
  o.Check();
  return recognizer::MakeTangMethod(std::move(models), o);
}

std::unique_ptr<recognizer::Method> LoadLiu(const RecognizeOptions& options) {
  recognizer::LiuModelSet set = recognizer::LoadLiuModels(options.models_dir);
  set.objects = ChooseModels(std::move(set.objects), options.obj_ids, options.models_dir);
  // The other methods' settings have no meaning here: say so rather than ignore them.
  if (!options.verify) throw InputError("--no-verify: liu detections are always verified");
  if (options.verify_starts >= 0) throw InputError("--verify-starts: not a setting of liu");
  if (options.min_mode_score >= 0) throw InputError("--min-mode-score: not a setting of liu");
  if (options.max_hypotheses > 0) throw InputError("--max-hypotheses: not a setting of liu");
  if (options.min_score != 1.0) throw InputError("--min-score: not a setting of liu");
  if (options.ppf_frames > 0) throw InputError("--ppf-frames: a setting of ppf models only");
  if (options.learn) throw InputError("--learn: liu models do not learn (mopg and mog6d do)");
  recognizer::LiuOptions o;
  o.threads = options.threads;
  if (options.min_fit >= 0) o.selection.min_fit = options.min_fit;
  if (options.verify_modes > 0) o.verify_hypotheses = options.verify_modes;
  if (options.verify_per_place >= 0) o.hypotheses_per_place = options.verify_per_place;
  if (options.liu_keypoints > 0) o.keypoints = options.liu_keypoints;
  if (!options.liu_sampling.empty()) o.sampling = options.liu_sampling;
  if (options.liu_frames > 0) o.frames = options.liu_frames;
  o.Check();
  return recognizer::MakeLiuMethod(std::move(set), o);
}

}  // namespace

std::unique_ptr<recognizer::Method> MakeMogMethodFor(recognizer::Vocabulary vocabulary,
                                                     std::vector<recognizer::ObjectModel> models,
                                                     const RecognizeOptions& options) {
  recognizer::RecognizerOptions o;
  o.threads = options.threads;
  o = recognizer::ApplyModelSettings(models, o);
  o.min_score = options.min_score;
  o.verify = options.verify;
  if (options.min_fit >= 0) o.min_fit = options.min_fit;
  if (options.verify_modes > 0) o.verify_modes = options.verify_modes;
  if (options.verify_per_place >= 0) o.verify_per_place = options.verify_per_place;
  if (options.verify_starts >= 0) o.verify_starts = options.verify_starts;
  if (options.min_mode_score >= 0) o.verify_min_mode_score = options.min_mode_score;
  o.Check();
  if (options.max_hypotheses > 0) o.correlation.max_hypotheses = options.max_hypotheses;
  if (options.ppf_frames > 0) throw InputError("--ppf-frames: a setting of ppf models only");
  std::optional<recognizer::LearnOptions> learn;
  if (options.learn) {
    learn.emplace();
    if (options.learn_min_fit >= 0) learn->min_fit = options.learn_min_fit;
    if (!std::all_of(models.begin(), models.end(),
                     [](const recognizer::ObjectModel& m) { return !m.surface.empty(); }))
      throw InputError(options.models_dir,
                       "--learn: learns from verified detections, and these models have no "
                       "surface sample to verify with");
  }
  return recognizer::MakeMogMethod(std::move(vocabulary), std::move(models), o, learn);
}

RecognizeOptions WithCalibratedMinFit(const RecognizeOptions& options) {
  RecognizeOptions out = options;
  if (out.min_fit < 0 && out.verify)
    if (const auto calibrated = CalibratedMinFit(out.models_dir, out.single_frame))
      out.min_fit = *calibrated;
  return out;
}

std::unique_ptr<recognizer::Method> LoadMethod(const RecognizeOptions& given) {
  // Without --min-fit: the folder's threshold calibrated in clutter at training, if it has one.
  const RecognizeOptions options = WithCalibratedMinFit(given);
  const std::string method = MethodOfModels(options.models_dir);
  if (method == "ppf") return LoadPpf(options);
  if (method == "tang") return LoadTang(given);  // (no calibrated fit threshold)
  if (method == "liu") return LoadLiu(options);
  return LoadMog(options);
}

std::unique_ptr<recognizer::Method> TrainPpfMethod(
    const std::vector<std::pair<int, std::shared_ptr<const Mesh>>>& meshes, int threads) {
  if (meshes.empty()) throw InputError("no meshes to train");
  if (threads < 0) throw InputError("threads: must be >= 0");
  recognizer::PpfOptions ppf;  // as `train --method ppf` and `recognize` with its defaults
  ppf.threads = threads;
  std::vector<recognizer::PpfModel> models(meshes.size());
  ParallelFor(int(meshes.size()), threads, [&](int i) {
    const auto& [obj_id, mesh] = meshes[std::size_t(i)];
    models[std::size_t(i)] =
        recognizer::TrainPpfModel(obj_id, mesh->source_path.stem().string(), *mesh, ppf);
  });
  ppf.Check();
  return recognizer::MakePpfMethod(std::move(models), ppf);
}

namespace internal {

void SaveLearnedModels(const recognizer::Method& method, const RecognizeOptions& options,
                       const RecognizeSummary& summary) {
  const std::vector<recognizer::ObjectModel> models = recognizer::MogModels(method);
  POSEBENCH_CHECK(!models.empty()) << "--save-models with a method that does not learn";
  const fs::path& out = options.learned_models_dir;
  CheckModelsFolder(out, /*overwrite=*/false);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw InputError(out, "cannot create the models folder: " + ec.message());
  for (const recognizer::ObjectModel& model : models)
    recognizer::SaveObjectModel(model, recognizer::ObjectModelPath(out, model.obj_id));
  fs::copy_file(recognizer::VocabularyPathIn(options.models_dir), recognizer::VocabularyPathIn(out),
                fs::copy_options::overwrite_existing, ec);
  if (ec) throw InputError(out, "cannot copy the vocabulary: " + ec.message());
  // The training record, with what was learned on top of it.
  json manifest = json::parse(ReadFileContents(options.models_dir / "models.json"));
  json learned = {{"data", options.data_dir.string()},
                  {"split", options.split},
                  {"detections", summary.learned_detections},
                  {"votes", summary.learned_votes},
                  {"objects", json::array()}};
  for (const recognizer::ObjectModel& model : models)
    learned["objects"].push_back({{"obj_id", model.obj_id},
                                  {"training_frames", model.training_frames},
                                  {"training_poses", model.training_poses},
                                  {"votes", model.training_votes},
                                  {"components", model.ComponentCount()},
                                  {"alpha", model.alpha}});
  manifest["learned"] = std::move(learned);
  WriteFileAtomically(out / "models.json", manifest.dump(2) + "\n");
}

TrainSummary RunTrainPpf(const TrainOptions& options, std::ostream* log) {
  CheckModelsFolder(options.out_dir, options.overwrite);
  const auto start = std::chrono::steady_clock::now();
  const BopReader reader(options.data_dir);
  const std::vector<int> obj_ids = options.obj_ids.empty() ? reader.ObjectIds() : options.obj_ids;
  if (obj_ids.empty()) throw InputError(reader.root() / "models", "no objects in models_info.json");
  const std::map<int, BopModelSource> sources = reader.ReadModelSources();
  recognizer::PpfOptions ppf;
  ppf.threads = options.threads;
  std::vector<recognizer::PpfModel> models(obj_ids.size());
  std::vector<double> seconds(obj_ids.size(), 0);
  ParallelFor(int(obj_ids.size()), options.threads, [&](int i) {
    const auto object_start = std::chrono::steady_clock::now();
    const int obj_id = obj_ids[std::size_t(i)];
    models[std::size_t(i)] = recognizer::TrainPpfModel(obj_id, ObjectName(sources, obj_id),
                                                       reader.ReadModel(obj_id), ppf);
    seconds[std::size_t(i)] = SecondsSince(object_start);
  });
  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (ec) throw InputError(options.out_dir, "cannot create the models folder: " + ec.message());
  json manifest = {{"method", "ppf"},
                   {"data", options.data_dir.string()},
                   {"sampling_fraction", ppf.sampling_fraction},
                   {"angle_bins", ppf.angle_bins},
                   {"objects", json::array()}};
  TrainSummary summary;
  for (std::size_t i = 0; i < models.size(); ++i) {
    const recognizer::PpfModel& model = models[i];
    const fs::path path = recognizer::PpfModelPath(options.out_dir, model.obj_id);
    recognizer::SavePpfModel(model, path);
    const std::size_t bytes = fs::file_size(path);
    manifest["objects"].push_back({{"obj_id", model.obj_id},
                                   {"name", model.name},
                                   {"diameter_m", model.diameter_m},
                                   {"sample_points", model.sample.size()},
                                   {"surface_points", model.surface.size()},
                                   {"bytes", bytes}});
    if (log)
      *log << "obj " << model.obj_id << " " << model.name << ": " << model.sample.size()
           << " points at " << Format("%.1f", 1e3 * model.sampling_m) << " mm, "
           << Format("%.2f", seconds[i]) << " s, " << Format("%.1f", double(bytes) / 1024.0)
           << " KiB\n";
  }
  WriteFileAtomically(options.out_dir / "models.json", manifest.dump(2) + "\n");
  summary.objects = int(models.size());
  summary.seconds = SecondsSince(start);
  if (log)
    *log << "trained " << summary.objects << " ppf models from the dataset's meshes in "
         << Format("%.1f", summary.seconds) << " s; models in " << options.out_dir.string() << "\n";
  return summary;
}

}  // namespace internal
}  // namespace posebench::pipelines
