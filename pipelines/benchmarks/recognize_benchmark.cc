#include "pipelines/benchmarks/recognize_benchmark.h"

#include <algorithm>
#include <cstdio>
#include <tuple>
#include <utility>
#include <vector>

#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/parallel.h"
#include "pipelines/recognize/dataset_frames.h"
#include "recognizer/recognizer.h"

namespace posebench::pipelines {
using internal::CamFromWorldOrThrow;
using internal::RecognizerInput;
using recognizer::ObjectModel;
using recognizer::RecognizerOptions;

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
  // The depth views of each scene: recognition verifies against them, as posebench recognize does.
  std::vector<std::vector<recognizer::DepthView>> scene_views;
  int frames = 0;
  const BopFrameParts parts{true, true, false};
  for (int scene_id : scene_ids) {
    const BopScene scene = reader.ReadScene(options.split, scene_id);
    scene_models.emplace_back(recognizer_options.kind, set.vocabulary.size(), recognizer_options);
    scene_views.emplace_back();
    for (int im_id : scene.ImageIds()) {
      const BopFrame frame = reader.ReadFrame(options.split, scene, im_id, parts);
      const Pose cam_from_world =
          CamFromWorldOrThrow(reader, options.split, scene_id, im_id, frame);
      const RgbdFrame& rgbd = RecognizerInput(reader, options.split, frame, scene_id);
      scene_models.back().AddFrame(
          recognizer::DescribeFrame(rgbd, set.vocabulary, recognizer_options),
          cam_from_world.Inverse());
      scene_views.back().push_back({rgbd.depth_m, rgbd.color_bgr, rgbd.intrinsics, cam_from_world});
      ++frames;
    }
  }

  const recognizer::Recognizer all(std::move(set.models), recognizer_options);
  const recognizer::Recognizer baseline(std::move(subset), recognizer_options);
  struct Timed {
    std::vector<double> seconds;
    recognizer::CorrelationCost cost;  // of the first round, summed over scenes
    double verification_s = 0;         // of the first round, summed over scenes
  };
  Timed timed_all, timed_baseline;
  for (int round = 0; round < options.repeats; ++round) {
    for (std::size_t k = 0; k < scene_models.size(); ++k) {
      for (auto [recognizer, timed] : {std::pair{&all, &timed_all}, {&baseline, &timed_baseline}}) {
        recognizer::RecognitionStats stats;
        recognizer->Recognize(scene_models[k], scene_views[k], &stats);
        timed->seconds.push_back(stats.seconds);
        if (round == 0) {
          timed->cost.Add(stats.cost);
          timed->verification_s += stats.verification_s + stats.cost.prescreen_s;
        }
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
      << options.repeats << " calls per scene and set (medians), "
      << (all.Verifies() ? "verified against the depth" : "not verified (models without surface)")
      << "\n";
  const double scenes = double(scene_models.size());
  for (auto [name, count, timed] : {std::tuple{"against all", all_size, &timed_all},
                                    {"baseline, the first", subset_size, &timed_baseline}}) {
    const recognizer::CorrelationCost& c = timed->cost;
    char line[512];
    std::snprintf(line, sizeof(line),
                  "%s %d models: %.1f ms per call (per call: %.1f ms correlation, %.1f ms mode "
                  "finding and %.1f ms verification CPU; %.0f component pairs, %.0f built, %.0f "
                  "hypotheses)\n",
                  name, count, median_ms(timed->seconds), 1e3 * c.correlation_s / scenes,
                  1e3 * c.modes_s / scenes, 1e3 * timed->verification_s / scenes,
                  double(c.pairs) / scenes, double(c.evaluated_pairs) / scenes,
                  double(c.hypotheses) / scenes);
    out << line;
  }
  char line[256];
  std::snprintf(line, sizeof(line), "ratio all/baseline: %.2f in time for %.2f in models\n",
                median_ms(timed_all.seconds) / median_ms(timed_baseline.seconds),
                double(all_size) / subset_size);
  out << line;
  return 0;
}

}  // namespace posebench::pipelines
