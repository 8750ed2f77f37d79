#include "pipelines/recognize/recognize.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>

#include "core/bop/bop_dataset.h"
#include "core/bop/results_csv.h"
#include "core/bop/stage_timing.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/util.h"
#include "pipelines/recognize/dataset_frames.h"
#include "recognizer/recognizer.h"

namespace posebench::pipelines {
using internal::CamFromWorldOrThrow;
using internal::Format;
using internal::RecognizerInput;
using internal::SecondsSince;
using recognizer::FrameWords;
using recognizer::ObjectModel;
using recognizer::RecognizerOptions;

void RecognizeOptions::Check() const {
  if (models_dir.empty()) throw InputError("--models: no models folder given");
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (out_csv.empty()) throw InputError("--out: no results file given");
  if (recognize_every < 0)
    throw InputError("--recognize-every: must be 0 (once per scene) or more");
  if (threads < 0) throw InputError("--threads: must be >= 0");
  if (max_hypotheses < 0) throw InputError("--max-hypotheses: must be >= 0 (0 = default)");
  if (!(min_fit < 0 || (min_fit > 0 && min_fit <= 1)))
    throw InputError("--min-fit: must be in (0, 1], got " + FormatNumber(min_fit));
  if (verify_modes < 0) throw InputError("--verify-modes: must be >= 1 (0 = default)");
  if (verify_starts < -1) throw InputError("--verify-starts: must be >= 0");
  if (min_mode_score < 0 && min_mode_score != -1)
    throw InputError("--min-mode-score: must be >= 0, got " + FormatNumber(min_mode_score));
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
  recognizer_options.verify = options.verify;
  if (options.min_fit >= 0) recognizer_options.min_fit = options.min_fit;
  if (options.verify_modes > 0) recognizer_options.verify_modes = options.verify_modes;
  if (options.verify_starts >= 0) recognizer_options.verify_starts = options.verify_starts;
  if (options.min_mode_score >= 0)
    recognizer_options.verify_min_mode_score = options.min_mode_score;
  recognizer_options.Check();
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
  std::vector<BopResult> rows;
  std::vector<ImageStageTiming> stage_rows;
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
    std::vector<Pose> cams_from_world;         // final_only: every image gets the final detections
    std::vector<recognizer::DepthView> views;  // the scene's depth so far, for verification
    double scene_seconds = 0;
    for (std::size_t i = 0; i < image_ids.size(); ++i) {
      const int im_id = image_ids[i];
      const BopFrame frame = reader.ReadFrame(options.split, scene, im_id, parts);
      const RgbdFrame& rgbd = RecognizerInput(reader, options.split, frame, scene_id);
      const auto image_start = std::chrono::steady_clock::now();
      Pose cam_from_world;
      if (options.single_frame) {
        scene_model.emplace(recognizer_options.kind, words, recognizer_options);
        views.clear();  // world = this camera
      } else {
        cam_from_world = CamFromWorldOrThrow(reader, options.split, scene_id, im_id, frame,
                                             ", or use --single-frame");
        if (!scene_model) scene_model.emplace(recognizer_options.kind, words, recognizer_options);
      }
      ImageStageTiming stages{scene_id, im_id};
      const FrameWords frame_words =
          recognizer::DescribeFrame(rgbd, set.vocabulary, recognizer_options);
      stages.features_s = SecondsSince(image_start);
      const auto integration_start = std::chrono::steady_clock::now();
      scene_model->AddFrame(frame_words, cam_from_world.Inverse());
      if (recognizer.Verifies())
        views.push_back({rgbd.depth_m, rgbd.color_bgr, rgbd.intrinsics, cam_from_world});
      stages.integration_s = SecondsSince(integration_start);
      const bool due = options.single_frame || i + 1 == image_ids.size() ||
                       (!final_only && (i + 1) % std::size_t(options.recognize_every) == 0);
      if (due) {
        recognizer::RecognitionStats stats;
        latest = recognizer.Recognize(*scene_model, views, &stats);
        scene_model->ResetRecentWords();
        recognition_seconds += stats.seconds;
        ++recognitions;
        stages.recognition_s = stats.seconds;
        stages.correlation_cpu_s = stats.cost.correlation_s;
        stages.modes_cpu_s = stats.cost.modes_s;
        stages.verification_cpu_s = stats.verification_s + stats.cost.prescreen_s;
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
  WriteBopResults(options.out_csv, rows);
  WriteStageTiming(StageTimingPathFor(options.out_csv), stage_rows);
  summary.seconds = SecondsSince(start);
  summary.mean_recognition_ms = recognitions ? 1e3 * recognition_seconds / recognitions : 0;
  if (log)
    *log << "recognized " << summary.images << " images of " << summary.scenes << " scenes with "
         << recognizer.models().size() << " models: " << summary.detections << " detections in "
         << Format("%.1f", summary.seconds) << " s (recognition "
         << Format("%.1f", summary.mean_recognition_ms) << " ms per call); results in "
         << options.out_csv.string() << ", stage timing in "
         << StageTimingPathFor(options.out_csv).string() << "\n";
  return summary;
}

}  // namespace posebench::pipelines
