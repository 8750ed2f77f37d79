#include "pipelines/benchmarks/liu_benchmark.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <utility>
#include <vector>

#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "pipelines/recognize/dataset_frames.h"
#include "recognizer/liu/liu.h"

namespace posebench::pipelines {
using internal::Format;
using internal::RecognizerInput;

void LiuBenchmarkOptions::Check() const {
  if (models_dir.empty()) throw InputError("--models: no models folder given");
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (frames < 1) throw InputError("--frames: must be >= 1, got " + std::to_string(frames));
  if (threads < 0) throw InputError("--threads: must be >= 0");
}

int RunLiuBenchmark(const LiuBenchmarkOptions& options, std::ostream& out) {
  options.Check();
  recognizer::LiuModelSet set = recognizer::LoadLiuModels(options.models_dir);
  const int models = int(set.objects.size());
  recognizer::LiuOptions liu;
  liu.threads = options.threads;
  const recognizer::LiuRecognizer recognizer(std::move(set), liu);

  const BopReader reader(options.data_dir);
  std::vector<std::pair<int, int>> images;  // scene_id, im_id
  std::map<int, BopScene> scenes;
  for (int scene_id : reader.SceneIds(options.split)) {
    scenes[scene_id] = reader.ReadScene(options.split, scene_id);
    for (int im_id : scenes[scene_id].ImageIds()) images.emplace_back(scene_id, im_id);
  }
  if (images.empty())
    throw InputError(reader.root() / options.split, "no images in split '" + options.split + "'");
  const std::size_t count = std::min(images.size(), std::size_t(options.frames));

  struct Stage {
    const char* name;
    double recognizer::LiuStats::*seconds;
    const char* paper;
  };
  const std::vector<Stage> stages = {
      {"normals and support plane", &recognizer::LiuStats::cloud_s, ""},
      {"keypoints and spheres (FPS)", &recognizer::LiuStats::sampling_s, "12.5 (sampling, GPU)"},
      {"descriptors (encoder)", &recognizer::LiuStats::encoder_s, "47.4 (features, GPU)"},
      {"nearest entries and votes", &recognizer::LiuStats::search_s, "186.2 (hypotheses)"},
      {"6-D cells and tau", &recognizer::LiuStats::cells_s, "(in hypotheses)"},
      {"verification (ICP, fit)", &recognizer::LiuStats::verification_s, "528.4 (refinement)"},
      {"total", &recognizer::LiuStats::seconds, "774.5"}};
  std::vector<std::vector<double>> ms(stages.size());
  long long keypoints = 0, votes = 0, detections = 0;
  const BopFrameParts parts{true, true, false};
  for (std::size_t i = 0; i < count; ++i) {
    const auto [scene_id, im_id] = images[i * images.size() / count];
    const BopFrame frame = reader.ReadFrame(options.split, scenes.at(scene_id), im_id, parts);
    const RgbdFrame& rgbd = RecognizerInput(reader, options.split, frame, scene_id);
    const std::vector<recognizer::DepthView> views{
        {rgbd.depth_m, rgbd.color_bgr, rgbd.intrinsics, Pose()}};
    recognizer::LiuStats stats;
    detections += (long long)recognizer.Recognize(views, &stats).size();
    keypoints += stats.keypoints;
    votes += stats.votes;
    for (std::size_t s = 0; s < stages.size(); ++s)
      ms[s].push_back(1000.0 * (stats.*(stages[s].seconds)));
  }
  out << "liu on " << count << " single frames of " << options.data_dir.string() << " (" << models
      << " models; " << Format("%.0f", double(keypoints) / double(count)) << " keypoints, "
      << Format("%.0f", double(votes) / double(count)) << " votes, "
      << Format("%.1f", double(detections) / double(count)) << " detections a frame)\n";
  char line[256];
  std::snprintf(line, sizeof(line), "%-30s %12s %10s   %s\n", "stage", "median ms", "mean ms",
                "paper ms (Tab. 5)");
  out << line;
  for (std::size_t s = 0; s < stages.size(); ++s) {
    std::vector<double> v = ms[s];
    std::sort(v.begin(), v.end());
    const double median = v[v.size() / 2];
    const double mean = std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
    std::snprintf(line, sizeof(line), "%-30s %12.1f %10.1f   %s\n", stages[s].name, median, mean,
                  stages[s].paper);
    out << line;
  }
  std::vector<double> total = ms.back();
  std::sort(total.begin(), total.end());
  out << "median total / the paper's 774.5 ms: " << Format("%.2f", total[total.size() / 2] / 774.5)
      << "\n";
  return 0;
}

}  // namespace posebench::pipelines
