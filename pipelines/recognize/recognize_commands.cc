#include "pipelines/recognize/recognize_commands.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/json_field.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/random.h"
#include "core/bop/results_csv.h"
#include "core/bop/stage_timing.h"
#include "recognizer/recognizer.h"

namespace posebench::tools {
namespace fs = std::filesystem;
using json = nlohmann::json;
using recognizer::CalibrationScene;
using recognizer::FrameWords;
using recognizer::ObjectModel;
using recognizer::RecognizerOptions;

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The camera pose of an image, which a scene model needs; else an error naming the scene's
// scene_camera.json (`advice` is appended to the reason).
Pose CamFromWorldOrThrow(const BopReader& reader, const std::string& split, int scene_id,
                         int im_id, const BopFrame& frame, const std::string& advice = "") {
  if (!frame.cam_from_world)
    throw InputError(reader.SceneDir(split, scene_id) / "scene_camera.json",
                     "image " + std::to_string(im_id) +
                         " has no camera pose (cam_R_w2c, cam_t_w2c); a scene model needs them" +
                         advice);
  return *frame.cam_from_world;
}

std::string SceneKey(int scene_id) {
  char key[16];
  std::snprintf(key, sizeof(key), "%06d", scene_id);
  return key;
}

std::string Format(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

// A frame of one object in a dataset: where it is and which annotation is the object.
struct ObjectFrame {
  int scene_id = 0;
  int im_id = 0;
  int gt_index = 0;
};

// Every frame showing obj_id in a split, in (scene, image) order.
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

// posebench.json's perturbed trajectories: cam_from_world per (scene, image).
std::map<int, std::vector<Pose>> ReadPerturbedTrajectories(const BopReader& reader) {
  const fs::path path = reader.root() / "posebench.json";
  const std::string text = reader.ReadPosebenchJson();
  if (text.empty())
    throw InputError(path, "--use-noisy-poses: no posebench.json (not a posebench turntable)");
  json document;
  try {
    document = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(path, std::string("not JSON: ") + e.what());
  }
  const JsonField root(document, path, "");
  if (!root.Has("trajectories"))
    throw InputError(path, "--use-noisy-poses: no 'trajectories' (written by posebench turntable)");
  const JsonField trajectories = root.Get("trajectories");
  std::map<int, std::vector<Pose>> out;
  for (const auto& [key, value] : document["trajectories"].items()) {
    const JsonField scene = trajectories.Get(key);
    const JsonField perturbed = scene.Get("perturbed");
    std::vector<Pose> poses;
    for (std::size_t i = 0; i < perturbed.ArraySize(); ++i) {
      const JsonField entry = perturbed.At(i);
      const std::vector<double> t_mm = entry.Get("cam_t_w2c").Numbers(3);
      poses.emplace_back(entry.Get("cam_R_w2c").Rotation(),
                         Eigen::Vector3d(t_mm[0], t_mm[1], t_mm[2]) * 1e-3);
    }
    out[std::atoi(key.c_str())] = std::move(poses);
  }
  return out;
}

std::string ObjectName(const std::map<int, BopModelSource>& sources, int obj_id) {
  const auto source = sources.find(obj_id);
  if (source != sources.end() && !source->second.source.empty())
    return fs::path(source->second.source).stem().string();
  return "obj_" + SceneKey(obj_id);
}

// The images of a frame as the recognizer takes them; a missing depth or color image is bad input.
RgbdFrame ToRgbdFrame(const BopReader& reader, const std::string& split, const BopFrame& frame,
                      int scene_id) {
  const fs::path scene_dir = reader.SceneDir(split, scene_id);
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", frame.im_id);
  if (frame.depth_m.empty())
    throw InputError(scene_dir / "depth" / name, "missing: the recognizer needs depth images");
  if (frame.color_bgr.empty())
    throw InputError(scene_dir / "rgb" / name, "missing: the recognizer needs color images");
  RgbdFrame rgbd;
  rgbd.color_bgr = frame.color_bgr;
  rgbd.depth_m = frame.depth_m;
  rgbd.intrinsics = frame.intrinsics;
  if (frame.cam_from_world) rgbd.world_from_cam = frame.cam_from_world->Inverse();
  return rgbd;
}

void CheckOutputFolder(const fs::path& out_dir, bool overwrite) {
  if (out_dir.empty()) throw InputError("--out: no models folder given");
  std::error_code ec;
  if (fs::exists(out_dir, ec)) {
    if (!fs::is_directory(out_dir, ec)) throw InputError(out_dir, "exists and is not a folder");
    if (!fs::is_empty(out_dir, ec) && !overwrite)
      throw InputError(out_dir, "is not empty (use --overwrite to replace the models in it)");
  }
}

}  // namespace

fs::path DefaultVocabularyPath() {
  if (const char* env = std::getenv("POSEBENCH_VOCABULARY")) return env;
  return POSEBENCH_DEFAULT_VOCABULARY;
}

// ---------------------------------------------------------------------------------------------
// train

void TrainOptions::Check() const {
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (!recognizer::ParseMixtureKind(method))
    throw InputError("--method: must be mog6d or mopg, got '" + method + "'");
  if (calibration_every < 2) throw InputError("--calibration-every: must be at least 2");
  if (calibration_views < 1) throw InputError("--calibration-views: must be at least 1");
  if (threads < 0) throw InputError("--threads: must be >= 0");
}

TrainSummary RunTrain(const TrainOptions& options, std::ostream* log) {
  options.Check();
  CheckOutputFolder(options.out_dir, options.overwrite);
  const BopReader reader(options.data_dir);
  const fs::path vocabulary_path =
      options.vocabulary.empty() ? DefaultVocabularyPath() : options.vocabulary;
  const recognizer::Vocabulary vocabulary = recognizer::Vocabulary::Load(vocabulary_path);
  if (vocabulary.descriptor_size() != recognizer::kSiftDescriptorSize)
    throw InputError(vocabulary_path, "its words have " + std::to_string(vocabulary.descriptor_size()) +
                                          " numbers, SIFT descriptors " +
                                          std::to_string(recognizer::kSiftDescriptorSize));
  RecognizerOptions recognizer_options;
  recognizer_options.kind = *recognizer::ParseMixtureKind(options.method);
  recognizer_options.max_word_ratio = options.word_ratio;
  recognizer_options.keypoints.sift_contrast_threshold = options.sift_contrast_threshold;
  recognizer_options.min_model_votes = options.min_votes;
  recognizer_options.threads = options.threads;
  recognizer_options.Check();

  const std::map<int, BopScene> scenes = ReadScenes(reader, options.split);
  if (scenes.empty())
    throw InputError(reader.root() / options.split, "no scenes in split '" + options.split + "'");
  std::vector<int> obj_ids = options.obj_ids.empty() ? reader.ObjectIds() : options.obj_ids;
  const std::map<int, BopModelSource> sources = reader.ReadModelSources();
  std::map<int, std::vector<Pose>> perturbed;
  if (options.use_noisy_poses) perturbed = ReadPerturbedTrajectories(reader);

  std::vector<std::vector<ObjectFrame>> frames_by_object;
  std::int64_t total_frames = 0;
  for (int obj_id : obj_ids) {
    frames_by_object.push_back(FramesOfObject(scenes, obj_id));
    if (frames_by_object.back().empty())
      throw InputError(reader.root() / options.split,
                       "no frame shows obj_id " + std::to_string(obj_id));
    total_frames += std::int64_t(frames_by_object.back().size());
  }

  TrainSummary summary;
  const auto start = std::chrono::steady_clock::now();
  ProgressBar progress(total_frames, "frames", options.quiet);
  std::int64_t done = 0;
  std::vector<ObjectModel> models;
  std::vector<CalibrationScene> calibration;
  const int threads = ResolveThreadCount(options.threads);
  for (std::size_t o = 0; o < obj_ids.size(); ++o) {
    const int obj_id = obj_ids[o];
    const std::vector<ObjectFrame>& frames = frames_by_object[o];
    recognizer::ObjectModelBuilder builder(obj_id, ObjectName(sources, obj_id), vocabulary,
                                           recognizer_options);
    // Frames are described in parallel batches and integrated in order (the output does not
    // depend on the thread count).
    const int batch = 2 * threads;
    for (std::size_t first = 0; first < frames.size(); first += std::size_t(batch)) {
      const int count = int(std::min<std::size_t>(std::size_t(batch), frames.size() - first));
      struct Described {
        FrameWords words;
        Pose cam_from_model;
        cv::Mat depth_m, mask;
        CameraIntrinsics intrinsics;
      };
      std::vector<Described> described(static_cast<std::size_t>(count));
      ParallelFor(count, threads, [&](int k) {
        const ObjectFrame& ref = frames[first + std::size_t(k)];
        const BopScene& scene = scenes.at(ref.scene_id);
        BopFrame frame = reader.ReadFrame(options.split, scene, ref.im_id);
        RgbdFrame rgbd = ToRgbdFrame(reader, options.split, frame, ref.scene_id);
        if (frame.masks_visib.size() <= std::size_t(ref.gt_index))
          throw InputError(reader.SceneDir(options.split, ref.scene_id) / "mask_visib",
                           "missing masks of image " + std::to_string(ref.im_id) +
                               " (training needs the object's visible mask)");
        Described& d = described[std::size_t(k)];
        d.mask = frame.masks_visib[std::size_t(ref.gt_index)];
        d.cam_from_model = frame.gt[std::size_t(ref.gt_index)].cam_from_model;
        if (options.use_noisy_poses) {
          const auto trajectory = perturbed.find(ref.scene_id);
          if (trajectory == perturbed.end() || std::size_t(ref.im_id) >= trajectory->second.size() ||
              !frame.cam_from_world)
            throw InputError(reader.root() / "posebench.json",
                             "--use-noisy-poses: no perturbed pose of scene " +
                                 std::to_string(ref.scene_id) + " image " + std::to_string(ref.im_id));
          // The object is fixed in the world; only the camera trajectory is perturbed.
          const Pose world_from_model = frame.cam_from_world->Inverse() * d.cam_from_model;
          d.cam_from_model = trajectory->second[std::size_t(ref.im_id)] * world_from_model;
        }
        d.words = recognizer::DescribeFrame(rgbd, vocabulary, recognizer_options, d.mask);
        d.depth_m = rgbd.depth_m;
        d.intrinsics = rgbd.intrinsics;
      });
      for (int k = 0; k < count; ++k) {
        Described& d = described[std::size_t(k)];
        const std::size_t index = first + std::size_t(k);
        if (int(index % std::size_t(options.calibration_every)) == options.calibration_every / 2) {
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
        }
      }
      done += count;
      progress.Update(done);
    }
    models.push_back(builder.Finish());
  }
  progress.Finish();
  summary.seconds = SecondsSince(start);
  summary.objects = int(models.size());

  const auto calibration_start = std::chrono::steady_clock::now();
  const recognizer::CalibrationSummary calibrated =
      recognizer::CalibrateThresholds(&models, calibration, recognizer_options);
  summary.calibration_seconds = SecondsSince(calibration_start);

  fs::create_directories(options.out_dir);
  vocabulary.Save(recognizer::VocabularyPathIn(options.out_dir));
  json manifest = {{"method", options.method},
                   {"data", options.data_dir.string()},
                   {"split", options.split},
                   {"noisy_poses", options.use_noisy_poses},
                   {"word_ratio", options.word_ratio},
                   {"sift_contrast", options.sift_contrast_threshold},
                   {"min_votes", options.min_votes},
                   {"vocabulary", vocabulary_path.string()},
                   {"vocabulary_provenance", vocabulary.provenance()},
                   {"kappa", calibrated.kappa},
                   {"calibration",
                    {{"scenes", int(calibration.size())},
                     {"frames", summary.calibration_frames},
                     {"true_scores", calibrated.true_scores},
                     {"false_scores", calibrated.false_scores},
                     {"true_q10", calibrated.true_q10},
                     {"false_q99", calibrated.false_q99},
                     {"train_true_positive_rate", calibrated.train_true_positive_rate},
                     {"train_false_positive_rate", calibrated.train_false_positive_rate}}},
                   {"objects", json::array()}};
  for (const ObjectModel& model : models) {
    const fs::path model_path = recognizer::ObjectModelPath(options.out_dir, model.obj_id);
    recognizer::SaveObjectModel(model, model_path);
    const std::size_t bytes = fs::file_size(model_path);  // the file just written, not re-encoded
    manifest["objects"].push_back({{"obj_id", model.obj_id},
                                   {"name", model.name},
                                   {"frames", model.training_frames},
                                   {"votes", model.training_votes},
                                   {"components", model.ComponentCount()},
                                   {"words", model.NonEmptyWords()},
                                   {"alpha", model.alpha},
                                   {"bytes", bytes}});
    if (log)
      *log << "obj " << model.obj_id << " " << model.name << ": " << model.training_frames
           << " frames, " << model.training_votes << " votes, " << model.ComponentCount()
           << " components in " << model.NonEmptyWords() << " words, "
           << Format("%.1f", double(bytes) / 1024.0) << " KiB\n";
  }
  WriteFileAtomically(options.out_dir / "models.json", manifest.dump(2) + "\n");
  if (log)
    *log << "keypoints per training frame: " << Format("%.1f", double(summary.detected) / std::max(1, summary.frames))
         << " SIFT in the mask, dropped " << Format("%.1f", double(summary.dropped_no_depth) / std::max(1, summary.frames))
         << " without depth, " << Format("%.1f", double(summary.dropped_grazing) / std::max(1, summary.frames))
         << " grazing, " << Format("%.1f", double(summary.dropped_edge) / std::max(1, summary.frames))
         << " on depth edges, " << Format("%.1f", double(summary.ambiguous) / std::max(1, summary.frames))
         << " ambiguous words; " << Format("%.1f", double(summary.votes) / std::max(1, summary.frames))
         << " votes\n";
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

// ---------------------------------------------------------------------------------------------
// recognize

void RecognizeOptions::Check() const {
  if (models_dir.empty()) throw InputError("--models: no models folder given");
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (out_csv.empty()) throw InputError("--out: no results file given");
  if (recognize_every < 0) throw InputError("--recognize-every: must be 0 (once per scene) or more");
  if (threads < 0) throw InputError("--threads: must be >= 0");
  if (max_hypotheses < 0) throw InputError("--max-hypotheses: must be >= 0 (0 = default)");
}

RecognizeSummary RunRecognize(const RecognizeOptions& options, std::ostream* log) {
  options.Check();
  recognizer::ModelSet set = recognizer::LoadModelSet(options.models_dir);
  if (!options.obj_ids.empty()) {
    std::vector<ObjectModel> chosen;
    for (int obj_id : options.obj_ids) {
      const auto it = std::find_if(set.models.begin(), set.models.end(),
                                   [&](const ObjectModel& m) { return m.obj_id == obj_id; });
      if (it == set.models.end())
        throw InputError("--objects: no model of obj_id " + std::to_string(obj_id) + " in " +
                         options.models_dir.string());
      chosen.push_back(std::move(*it));
    }
    set.models = std::move(chosen);
  }
  const BopReader reader(options.data_dir);
  RecognizerOptions recognizer_options;
  recognizer_options.threads = options.threads;
  recognizer_options = recognizer::ApplyModelSettings(set.models, recognizer_options);
  recognizer_options.min_score = options.min_score;
  if (options.max_hypotheses > 0)
    recognizer_options.correlation.max_hypotheses = options.max_hypotheses;
  const recognizer::Recognizer recognizer(std::move(set.models), recognizer_options);

  std::vector<int> scene_ids = reader.SceneIds(options.split);
  if (scene_ids.empty())
    throw InputError(reader.root() / options.split, "no scenes in split '" + options.split + "'");
  if (!options.scene_ids.empty()) {
    for (int id : options.scene_ids)
      if (!std::binary_search(scene_ids.begin(), scene_ids.end(), id))
        throw InputError("--scenes: no scene " + std::to_string(id) + " in " +
                         (reader.root() / options.split).string());
    scene_ids = options.scene_ids;
  }
  std::map<int, BopScene> scenes;
  std::int64_t total_images = 0;
  for (int id : scene_ids) {
    scenes[id] = reader.ReadScene(options.split, id);
    total_images += std::int64_t(scenes[id].ImageIds().size());
  }

  RecognizeSummary summary;
  std::vector<recognizer::eval::BopResult> rows;
  std::vector<recognizer::eval::ImageStageTiming> stage_rows;
  const auto start = std::chrono::steady_clock::now();
  ProgressBar progress(total_images, "images", options.quiet);
  std::int64_t done = 0;
  double recognition_seconds = 0;
  int recognitions = 0;
  const BopFrameParts parts{true, true, false};
  for (int scene_id : scene_ids) {
    const BopScene& scene = scenes.at(scene_id);
    const std::vector<int> image_ids = scene.ImageIds();
    const int words = set.vocabulary.size();
    std::optional<recognizer::SceneModel> scene_model;
    std::vector<recognizer::Detection> latest;
    const bool final_only = options.recognize_every == 0 && !options.single_frame;
    std::vector<Pose> cams_from_world;  // final_only: every image gets the final detections
    double scene_seconds = 0;
    for (std::size_t i = 0; i < image_ids.size(); ++i) {
      const int im_id = image_ids[i];
      const BopFrame frame = reader.ReadFrame(options.split, scene, im_id, parts);
      const RgbdFrame rgbd = ToRgbdFrame(reader, options.split, frame, scene_id);
      const auto image_start = std::chrono::steady_clock::now();
      Pose cam_from_world;
      if (options.single_frame) {
        scene_model.emplace(recognizer_options.kind, words, recognizer_options);
      } else {
        cam_from_world = CamFromWorldOrThrow(reader, options.split, scene_id, im_id, frame,
                                             ", or use --single-frame");
        if (!scene_model) scene_model.emplace(recognizer_options.kind, words, recognizer_options);
      }
      recognizer::eval::ImageStageTiming stages{scene_id, im_id};
      const FrameWords frame_words =
          recognizer::DescribeFrame(rgbd, set.vocabulary, recognizer_options);
      stages.features_s = SecondsSince(image_start);
      const auto integration_start = std::chrono::steady_clock::now();
      scene_model->AddFrame(frame_words, cam_from_world.Inverse());
      stages.integration_s = SecondsSince(integration_start);
      const bool due = options.single_frame || i + 1 == image_ids.size() ||
                       (!final_only && (i + 1) % std::size_t(options.recognize_every) == 0);
      if (due) {
        recognizer::RecognitionStats stats;
        latest = recognizer.Recognize(*scene_model, &stats);
        scene_model->ResetRecentWords();
        recognition_seconds += stats.seconds;
        ++recognitions;
        stages.recognition_s = stats.seconds;
        stages.correlation_cpu_s = stats.cost.correlation_s;
        stages.modes_cpu_s = stats.cost.modes_s;
      }
      stage_rows.push_back(stages);
      const double image_seconds = SecondsSince(image_start);
      scene_seconds += image_seconds;
      if (final_only) {
        cams_from_world.push_back(cam_from_world);
      } else {
        for (const recognizer::Detection& detection : latest)
          rows.push_back({scene_id, im_id, detection.obj_id, detection.score,
                          cam_from_world * detection.world_from_model, image_seconds});
        summary.detections += int(latest.size());
      }
      ++summary.images;
      progress.Update(++done);
    }
    if (final_only) {
      // The scene's time spread over its images (BOP's time is per image).
      const double per_image = scene_seconds / double(std::max<std::size_t>(1, image_ids.size()));
      for (std::size_t i = 0; i < image_ids.size(); ++i)
        for (const recognizer::Detection& detection : latest)
          rows.push_back({scene_id, image_ids[i], detection.obj_id, detection.score,
                          cams_from_world[i] * detection.world_from_model, per_image});
      summary.detections += int(latest.size() * image_ids.size());
    }
    ++summary.scenes;
  }
  progress.Finish();
  recognizer::eval::WriteBopResults(options.out_csv, rows);
  recognizer::eval::WriteStageTiming(recognizer::eval::StageTimingPathFor(options.out_csv),
                                     stage_rows);
  summary.seconds = SecondsSince(start);
  summary.mean_recognition_ms = recognitions ? 1e3 * recognition_seconds / recognitions : 0;
  if (log)
    *log << "recognized " << summary.images << " images of " << summary.scenes << " scenes with "
         << recognizer.models().size() << " models: " << summary.detections << " detections in "
         << Format("%.1f", summary.seconds) << " s (recognition "
         << Format("%.1f", summary.mean_recognition_ms) << " ms per call); results in "
         << options.out_csv.string() << ", stage timing in "
         << recognizer::eval::StageTimingPathFor(options.out_csv).string() << "\n";
  return summary;
}

// ---------------------------------------------------------------------------------------------
// compare-models

void RecognizeBenchmarkOptions::Check() const {
  if (models_dir.empty()) throw InputError("--models: no models folder given");
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (subset < 1) throw InputError("--subset: must be >= 1, got " + std::to_string(subset));
  if (repeats < 1) throw InputError("--repeats: must be >= 1, got " + std::to_string(repeats));
  if (threads < 0) throw InputError("--threads: must be >= 0");
}

int RunRecognizeBenchmark(const RecognizeBenchmarkOptions& options, std::ostream& out) {
  options.Check();
  recognizer::ModelSet set = recognizer::LoadModelSet(options.models_dir);
  if (set.models.empty()) throw InputError(options.models_dir, "no models");
  std::stable_sort(set.models.begin(), set.models.end(),
                   [](const ObjectModel& a, const ObjectModel& b) { return a.obj_id < b.obj_id; });
  const int subset_size = std::min<int>(options.subset, int(set.models.size()));
  std::vector<ObjectModel> subset(set.models.begin(), set.models.begin() + subset_size);
  const int all_size = int(set.models.size());
  RecognizerOptions recognizer_options;
  recognizer_options.threads = options.threads;
  recognizer_options = recognizer::ApplyModelSettings(set.models, recognizer_options);

  // The scene models, each built once from all the frames of a scene.
  const BopReader reader(options.data_dir);
  const std::vector<int> scene_ids = reader.SceneIds(options.split);
  if (scene_ids.empty())
    throw InputError(reader.root() / options.split, "no scenes in split '" + options.split + "'");
  std::vector<recognizer::SceneModel> scene_models;
  int frames = 0;
  const BopFrameParts parts{true, true, false};
  for (int scene_id : scene_ids) {
    const BopScene scene = reader.ReadScene(options.split, scene_id);
    scene_models.emplace_back(recognizer_options.kind, set.vocabulary.size(), recognizer_options);
    for (int im_id : scene.ImageIds()) {
      const BopFrame frame = reader.ReadFrame(options.split, scene, im_id, parts);
      const Pose cam_from_world = CamFromWorldOrThrow(reader, options.split, scene_id, im_id, frame);
      const RgbdFrame rgbd = ToRgbdFrame(reader, options.split, frame, scene_id);
      scene_models.back().AddFrame(
          recognizer::DescribeFrame(rgbd, set.vocabulary, recognizer_options),
          cam_from_world.Inverse());
      ++frames;
    }
  }

  const recognizer::Recognizer all(std::move(set.models), recognizer_options);
  const recognizer::Recognizer baseline(std::move(subset), recognizer_options);
  struct Timed {
    std::vector<double> seconds;
    recognizer::CorrelationCost cost;  // of the first round, summed over scenes
  };
  Timed timed_all, timed_baseline;
  for (int round = 0; round < options.repeats; ++round) {
    for (const recognizer::SceneModel& scene : scene_models) {
      for (auto [recognizer, timed] : {std::pair{&all, &timed_all}, {&baseline, &timed_baseline}}) {
        recognizer::RecognitionStats stats;
        recognizer->Recognize(scene, &stats);
        timed->seconds.push_back(stats.seconds);
        if (round == 0) timed->cost.Add(stats.cost);
      }
    }
  }
  const auto median_ms = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return 1e3 * (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
  };
  const int threads = ResolveThreadCount(options.threads);
  out << "recognize benchmark: " << scene_models.size() << " scene models of "
      << options.data_dir.string() << " (" << frames << " frames), " << all_size
      << " models and the first " << subset_size << ", " << threads << " threads, "
      << options.repeats << " calls per scene and set (medians)\n";
  const double scenes = double(scene_models.size());
  for (auto [name, count, timed] : {std::tuple{"against all", all_size, &timed_all},
                                    {"baseline, the first", subset_size, &timed_baseline}}) {
    const recognizer::CorrelationCost& c = timed->cost;
    char line[512];
    std::snprintf(line, sizeof(line),
                  "%s %d models: %.1f ms per call (per call: %.1f ms correlation and %.1f ms mode "
                  "finding CPU; %.0f component pairs, %.0f built, %.0f hypotheses)\n",
                  name, count, median_ms(timed->seconds), 1e3 * c.correlation_s / scenes,
                  1e3 * c.modes_s / scenes, double(c.pairs) / scenes,
                  double(c.evaluated_pairs) / scenes, double(c.hypotheses) / scenes);
    out << line;
  }
  char line[256];
  std::snprintf(line, sizeof(line), "ratio all/baseline: %.2f in time for %.2f in models\n",
                median_ms(timed_all.seconds) / median_ms(timed_baseline.seconds),
                double(all_size) / subset_size);
  out << line;
  return 0;
}

void CompareModelsOptions::Check() const {
  if (models_dir.empty()) throw InputError("--models: no models folder given");
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (every < 1) throw InputError("--every: must be at least 1");
  if (!(max_translation_m >= 0) || !std::isfinite(max_translation_m))
    throw InputError("--max-translation: must be a finite number of meters >= 0");
  if (threads < 0) throw InputError("--threads: must be >= 0");
  if (max_hypotheses < 0) throw InputError("--max-hypotheses: must be >= 0 (0 = default)");
}

CompareModelsSummary RunCompareModels(const CompareModelsOptions& options, std::ostream& out) {
  options.Check();
  recognizer::ModelSet set = recognizer::LoadModelSet(options.models_dir);
  const BopReader reader(options.data_dir);
  RecognizerOptions recognizer_options;
  recognizer_options.threads = 1;  // trials run in parallel instead
  recognizer_options = recognizer::ApplyModelSettings(set.models, recognizer_options);
  if (options.max_hypotheses > 0)
    recognizer_options.correlation.max_hypotheses = options.max_hypotheses;
  const recognizer::Recognizer recognizer(std::move(set.models), recognizer_options);
  const std::vector<ObjectModel>& models = recognizer.models();
  std::map<int, int> index_of_obj;
  for (int i = 0; i < int(models.size()); ++i) index_of_obj[models[std::size_t(i)].obj_id] = i;

  const std::map<int, BopScene> scenes = ReadScenes(reader, options.split);
  if (scenes.empty())
    throw InputError(reader.root() / options.split, "no scenes in split '" + options.split + "'");
  // Trials: the paper's evaluation models of one frame in five (`every`) of an object's second
  // sequences (all its elevations). The frames of an object split into `every` disjoint subsets
  // (offsets 0 .. every-1), so each object gives `every` independent evaluation models.
  struct Trial {
    int obj_id = 0, offset = 0;
    std::vector<ObjectFrame> frames;
    Pose world_from_model;  // the random rigid transform (ground truth)
    int predicted = -1;     // obj_id of the best-scoring model, -1 when none
    double best_score = 0, translation_error_m = 0, rotation_error_deg = 0, seconds = 0;
    recognizer::CorrelationCost cost;     // summed over the models compared
    int components = 0;                   // of the evaluation model
    std::vector<double> densities;        // best mode density per model (0 = no mode)
  };
  std::vector<Trial> trials;
  for (int obj_id : reader.ObjectIds()) {
    if (!index_of_obj.count(obj_id)) {
      out << "obj " << obj_id << ": no trained model, skipped\n";
      continue;
    }
    const std::vector<ObjectFrame> frames = FramesOfObject(scenes, obj_id);
    for (int offset = 0; offset < options.every && offset < int(frames.size()); ++offset) {
      Trial trial;
      trial.obj_id = obj_id;
      trial.offset = offset;
      for (std::size_t i = std::size_t(offset); i < frames.size(); i += std::size_t(options.every))
        trial.frames.push_back(frames[i]);
      std::mt19937_64 rng(DeriveSeed(options.seed, std::uint64_t(obj_id), std::uint64_t(offset)));
      const Eigen::Quaterniond rotation = RandomRotation(rng);
      Eigen::Vector3d translation;
      for (int a = 0; a < 3; ++a)
        translation(a) = UniformIn(rng, -options.max_translation_m, options.max_translation_m);
      trial.world_from_model = Pose(rotation, translation);
      trials.push_back(std::move(trial));
    }
  }
  if (trials.empty()) throw InputError(options.data_dir, "no object of the dataset has a trained model");

  const int words = set.vocabulary.size();
  ProgressBar progress(std::int64_t(trials.size()), "models", options.quiet);
  std::atomic<std::int64_t> done{0};
  ParallelFor(int(trials.size()), options.threads, [&](int t) {
    Trial& trial = trials[std::size_t(t)];
    recognizer::SceneModel evaluation(recognizer_options.kind, words, recognizer_options);
    for (const ObjectFrame& ref : trial.frames) {
      const BopFrame frame = reader.ReadFrame(options.split, scenes.at(ref.scene_id), ref.im_id);
      const RgbdFrame rgbd = ToRgbdFrame(reader, options.split, frame, ref.scene_id);
      cv::Mat mask;
      if (frame.masks_visib.size() > std::size_t(ref.gt_index))
        mask = frame.masks_visib[std::size_t(ref.gt_index)];
      const FrameWords view = recognizer::DescribeFrame(rgbd, set.vocabulary, recognizer_options, mask);
      const Pose& cam_from_model = frame.gt[std::size_t(ref.gt_index)].cam_from_model;
      evaluation.AddFrame(view, trial.world_from_model * cam_from_model.Inverse());
    }
    trial.components = evaluation.ComponentCount();
    const auto start = std::chrono::steady_clock::now();
    double best = 0;
    for (const ObjectModel& model : models) {
      trial.densities.push_back(0);
      if (model.alpha <= 0) continue;
      const std::vector<recognizer::Mode> modes =
          recognizer.Correlate(model, evaluation, &trial.cost);
      if (modes.empty()) continue;
      trial.densities.back() = modes.front().density;
      const double score = modes.front().density / model.alpha;
      if (score > best) {
        best = score;
        trial.predicted = model.obj_id;
        const Pose estimate = recognizer::Recognizer::WorldFromModel(model, modes.front());
        trial.translation_error_m = estimate.TranslationDistanceTo(trial.world_from_model);
        trial.rotation_error_deg = estimate.RotationAngleTo(trial.world_from_model) * kRadToDeg;
      }
    }
    trial.best_score = best;
    trial.seconds = SecondsSince(start);
    progress.Update(++done);
  });
  progress.Finish();

  // Figures: recognition rate, confusion matrix, pose errors of correct matches (seed 000
  // figures 2 and 3).
  CompareModelsSummary summary;
  summary.trials = int(trials.size());
  std::vector<double> translation_errors, rotation_errors, seconds;
  double mean_pairs = 0, mean_hypotheses = 0, mean_components = 0, mean_built = 0;
  double mean_correlation_s = 0, mean_modes_s = 0;
  for (const Trial& trial : trials) {
    mean_pairs += double(trial.cost.pairs) / double(trials.size());
    mean_built += double(trial.cost.evaluated_pairs) / double(trials.size());
    mean_correlation_s += trial.cost.correlation_s / double(trials.size());
    mean_modes_s += trial.cost.modes_s / double(trials.size());
    mean_hypotheses += double(trial.cost.hypotheses) / double(trials.size());
    mean_components += double(trial.components) / double(trials.size());
  }
  std::map<int, std::map<int, int>> confusion;  // true obj_id -> predicted obj_id (-1 none)
  for (const Trial& trial : trials) {
    ++confusion[trial.obj_id][trial.predicted];
    seconds.push_back(trial.seconds);
    if (trial.predicted == trial.obj_id) {
      ++summary.correct;
      translation_errors.push_back(trial.translation_error_m);
      rotation_errors.push_back(trial.rotation_error_deg);
    }
  }
  summary.recognition_rate = double(summary.correct) / summary.trials;
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  auto mean_std = [](const std::vector<double>& v) {
    double mean = 0, var = 0;
    for (double x : v) mean += x;
    if (!v.empty()) mean /= double(v.size());
    for (double x : v) var += (x - mean) * (x - mean);
    if (v.size() > 1) var /= double(v.size() - 1);
    return std::pair<double, double>(mean, std::sqrt(var));
  };
  summary.median_translation_error_m = median(translation_errors);
  summary.median_rotation_error_deg = median(rotation_errors);
  const auto [t_mean, t_std] = mean_std(translation_errors);
  const auto [r_mean, r_std] = mean_std(rotation_errors);

  out << "confusion matrix (rows: true obj_id, columns: recognized obj_id, '-' none)\n      ";
  for (const ObjectModel& model : models) out << Format("%5.0f", model.obj_id);
  out << "    -   rate\n";
  for (const auto& [obj_id, row] : confusion) {
    out << Format("%5.0f ", obj_id);
    int total = 0;
    for (const auto& [predicted, count] : row) total += count;
    for (const ObjectModel& model : models) {
      const auto cell = row.find(model.obj_id);
      out << Format("%5.0f", cell == row.end() ? 0 : cell->second);
    }
    const auto none = row.find(-1);
    out << Format("%5.0f", none == row.end() ? 0 : none->second);
    const auto right = row.find(obj_id);
    out << Format("  %4.2f\n", right == row.end() ? 0.0 : double(right->second) / total);
  }
  out << "recognition rate: " << summary.correct << " / " << summary.trials << " = "
      << Format("%.1f %%", 100 * summary.recognition_rate) << "\n";
  out << "correct matches: translation error mean " << Format("%.2f", t_mean * 1e3) << " mm, std "
      << Format("%.2f", t_std * 1e3) << " mm, median "
      << Format("%.2f", summary.median_translation_error_m * 1e3) << " mm; rotation error mean "
      << Format("%.2f", r_mean) << " deg, std " << Format("%.2f", r_std) << " deg, median "
      << Format("%.2f", summary.median_rotation_error_deg) << " deg\n";
  out << "comparison of one evaluation model with " << models.size() << " models: median "
      << Format("%.1f", median(seconds) * 1e3) << " ms (evaluation models of "
      << Format("%.0f", mean_components) << " components on average: "
      << Format("%.0f", mean_pairs) << " component pairs of which " << Format("%.0f", mean_built)
      << " could pass the pruning, " << Format("%.0f", mean_hypotheses)
      << " hypotheses after pruning; mean " << Format("%.1f", mean_correlation_s * 1e3)
      << " ms correlation, " << Format("%.1f", mean_modes_s * 1e3) << " ms mode finding)\n";

  if (!options.out_json.empty()) {
    json trials_json = json::array();
    for (const Trial& trial : trials)
      trials_json.push_back({{"obj_id", trial.obj_id},
                             {"offset", trial.offset},
                             {"frames", trial.frames.size()},
                             {"predicted", trial.predicted},
                             {"score", trial.best_score},
                             {"translation_error_m", trial.translation_error_m},
                             {"rotation_error_deg", trial.rotation_error_deg},
                             {"best_density_per_model", trial.densities}});
    const json document = {{"recognition_rate", summary.recognition_rate},
                           {"trials", summary.trials},
                           {"correct", summary.correct},
                           {"median_translation_error_m", summary.median_translation_error_m},
                           {"median_rotation_error_deg", summary.median_rotation_error_deg},
                           {"mean_translation_error_m", t_mean},
                           {"std_translation_error_m", t_std},
                           {"mean_rotation_error_deg", r_mean},
                           {"std_rotation_error_deg", r_std},
                           {"per_trial", trials_json}};
    WriteFileAtomically(options.out_json, document.dump(2) + "\n");
  }
  return summary;
}

}  // namespace posebench::tools
