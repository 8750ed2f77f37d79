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
#include "pipelines/recognize/external.h"
#include "pipelines/recognize/fit_calibration.h"
#include "pipelines/recognize/methods.h"
#include "recognizer/method.h"
#include "recognizer/recognizer.h"

namespace posebench::pipelines {
namespace fs = std::filesystem;
using internal::CamFromWorldOrThrow;
using internal::Format;
using internal::RecognizerInput;
using internal::SecondsSince;

void RecognizeOptions::Check() const {
  if (models_dir.empty() && command.empty())
    throw InputError("--models: no models folder given (or --command for an external program)");
  if (!models_dir.empty() && !command.empty())
    throw InputError("--command: runs an external program instead of --models; give one of them");
  if (!command.empty() &&
      (single_frame || recognize_every != 0 || !scene_ids.empty() || !obj_ids.empty()))
    throw InputError(
        "--command: the external program sees the whole split; --single-frame, "
        "--recognize-every, --scenes and --objects are settings of posebench's own methods");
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
  if (verify_per_place < -1) throw InputError("--verify-per-place: must be >= 0 (0 = no limit)");
  if (ppf_frames < 0) throw InputError("--ppf-frames: must be >= 1 (0 = default)");
  if (liu_keypoints < 0) throw InputError("--liu-keypoints: must be >= 1 (0 = default)");
  if (liu_frames < 0) throw InputError("--liu-frames: must be >= 1 (0 = default)");
  if (min_mode_score < 0 && min_mode_score != -1)
    throw InputError("--min-mode-score: must be >= 0, got " + FormatNumber(min_mode_score));
  if (!learn && (learn_min_fit >= 0 || !learned_models_dir.empty()))
    throw InputError(learn_min_fit >= 0 ? "--learn-min-fit: a setting of --learn"
                                        : "--save-models: writes what --learn learned");
  if (learn && !command.empty())
    throw InputError("--learn: posebench's MoG models learn, not an external program");
  if (learn && !verify)
    throw InputError("--learn: learns from verified detections only; drop --no-verify");
  if (learn_min_fit >= 0) recognizer::LearnOptions{learn_min_fit}.Check();
}

RecognizeSummary RunRecognize(const RecognizeOptions& options, std::ostream* log) {
  options.Check();
  if (!options.command.empty()) return internal::RunExternalRecognize(options, log);
  if (!options.learned_models_dir.empty()) {
    // Refused before the run, not after it.
    std::error_code ec;
    if (fs::exists(options.learned_models_dir, ec) &&
        fs::equivalent(options.learned_models_dir, options.models_dir, ec))
      throw InputError("--save-models: must be another folder than --models");
    internal::CheckModelsFolder(options.learned_models_dir, /*overwrite=*/false);
  }
  const std::unique_ptr<recognizer::Method> method = LoadMethod(options);
  const BopReader reader(options.data_dir);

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
    std::unique_ptr<recognizer::SceneSession> session;
    std::vector<recognizer::Detection> latest;
    const bool final_only = options.recognize_every == 0 && !options.single_frame;
    std::vector<Pose> cams_from_world;  // final_only: every image gets the final detections
    double scene_seconds = 0;
    for (std::size_t i = 0; i < image_ids.size(); ++i) {
      const int im_id = image_ids[i];
      const BopFrame frame = reader.ReadFrame(options.split, scene, im_id, parts);
      const RgbdFrame& rgbd = RecognizerInput(reader, options.split, frame, scene_id);
      const auto image_start = std::chrono::steady_clock::now();
      Pose cam_from_world;  // single frame: world = this camera
      if (options.single_frame || !session) session = method->NewScene();
      if (!options.single_frame)
        cam_from_world = CamFromWorldOrThrow(reader, options.split, scene_id, im_id, frame,
                                             ", or use --single-frame");
      ImageStageTiming stages{scene_id, im_id};
      recognizer::FrameSeconds frame_seconds;
      session->AddFrame(rgbd, cam_from_world, &frame_seconds);
      stages.features_s = frame_seconds.features_s;
      stages.integration_s = frame_seconds.integration_s;
      const bool due = options.single_frame || i + 1 == image_ids.size() ||
                       (!final_only && (i + 1) % std::size_t(options.recognize_every) == 0);
      if (due) {
        recognizer::RecognitionSeconds recognition;
        latest = session->Recognize(&recognition);
        if (options.learn && (options.single_frame || i + 1 == image_ids.size())) {
          for (const recognizer::LearnedDetection& learned : session->Learn(latest)) {
            ++summary.learned_detections;
            summary.learned_votes += learned.votes;
          }
        }
        recognition_seconds += recognition.seconds;
        ++recognitions;
        stages.recognition_s = recognition.seconds;
        stages.correlation_cpu_s = recognition.correlation_cpu_s;
        stages.modes_cpu_s = recognition.modes_cpu_s;
        stages.verification_cpu_s = recognition.verification_cpu_s;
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
  if (!options.learned_models_dir.empty()) internal::SaveLearnedModels(*method, options, summary);
  WriteBopResults(options.out_csv, rows);
  WriteStageTiming(StageTimingPathFor(options.out_csv), stage_rows);
  summary.seconds = SecondsSince(start);
  summary.mean_recognition_ms = recognitions ? 1e3 * recognition_seconds / recognitions : 0;
  if (log)
    *log << "recognized " << summary.images << " images of " << summary.scenes << " scenes with "
         << method->model_count() << " " << method->name() << " models: " << summary.detections
         << " detections in " << Format("%.1f", summary.seconds) << " s (recognition "
         << Format("%.1f", summary.mean_recognition_ms) << " ms per call); results in "
         << options.out_csv.string() << ", stage timing in "
         << StageTimingPathFor(options.out_csv).string() << "\n";
  if (log && options.verify && options.min_fit < 0 && !options.models_dir.empty())
    if (const auto calibrated = CalibratedMinFit(options.models_dir, options.single_frame))
      *log << "fit threshold " << Format("%.3f", *calibrated)
           << ", calibrated in clutter when the models were trained (--min-fit overrides)\n";
  if (log && options.learn)
    *log << "learned " << summary.learned_votes << " votes from " << summary.learned_detections
         << " detections"
         << (options.learned_models_dir.empty()
                 ? std::string()
                 : "; models in " + options.learned_models_dir.string())
         << "\n";
  return summary;
}

}  // namespace posebench::pipelines
