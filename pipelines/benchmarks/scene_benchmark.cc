#include "pipelines/benchmarks/scene_benchmark.h"

#include <iomanip>
#include <map>
#include <random>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/parallel.h"
#include "pipelines/datagen/scene_generator.h"

namespace posebench::pipelines {

namespace {

namespace fs = std::filesystem;

// The scene of issue 4's target: 10 objects on a table, 8 cameras.
constexpr char kBenchmarkScene[] = R"({
  "description": "posebench bench scene: 10 default objects on a table, an orbit of 8 cameras.",
  "seed": 0,
  "objects": [
    {"name": "obj_01_box"}, {"name": "obj_02_can"}, {"name": "obj_03_bottle"},
    {"name": "obj_04_jar"}, {"name": "obj_05_mug"}, {"name": "obj_06_box"},
    {"name": "obj_07_can"}, {"name": "obj_08_bottle"}, {"name": "obj_09_jar"},
    {"name": "obj_10_mug"}
  ],
  "support": {"table": {"size_m": [1.2, 0.8], "texture": "wood"}},
  "drop": {"region_m": [[-0.25, -0.18], [0.25, 0.18]], "height_m": [0.05, 0.3]},
  "camera": {"orbit": {"elevations_deg": [40], "azimuths_deg": [0, 45, 90, 135, 180, 225, 270, 315],
                       "distance_m": 0.9, "target_m": [0, 0, 0.05]}},
  "sensor": {"profile": "kinect_v1"}
}
)";

// Removes the folder when the benchmark ends, however it ends.
struct TemporaryFolder {
  fs::path path;
  ~TemporaryFolder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void PrintRun(const char* label, const SceneGenerationSummary& s, bool target, std::ostream& out) {
  const double steady_s = s.seconds - s.setup_seconds;
  const double per = s.arrangements.empty() ? 0.0 : 1.0 / s.arrangements.size();
  out << std::fixed << std::setprecision(2) << label << ": " << s.frames_written << " frames in "
      << s.seconds << " s (" << s.frames_written / s.seconds << " frames/s); setup "
      << s.setup_seconds << " s; after it " << s.frames_written / steady_s << " frames/s"
      << (target ? " (target >= 10)" : "") << "; per arrangement: settling "
      << s.settle_seconds * per << " s, rendering and writing "
      << (steady_s - s.settle_seconds) * per << " s\n";
}

}  // namespace

void SceneBenchmarkOptions::Check() const {
  if (scenes < 1 || scenes > 1000) throw InputError("--scenes: must be in 1..1000");
  if (threads < 0 || threads > 256) throw InputError("--threads: must be in 0..256");
  if (!config_path.empty() && !fs::is_regular_file(config_path))
    throw InputError(config_path, "--config: no such file");
}

int RunSceneBenchmark(const SceneBenchmarkOptions& options, std::ostream& out) {
  options.Check();
  TemporaryFolder dir{fs::temp_directory_path() /
                      ("posebench_bench_scene_" + std::to_string(std::random_device{}()))};
  fs::path config = options.config_path;
  if (config.empty()) {
    config = dir.path / "bench_scene.json";
    WriteFileAtomically(config, kBenchmarkScene);
  }
  const int threads = ResolveThreadCount(options.threads);
  out << "scene benchmark: " << config.filename().string() << ", " << options.scenes
      << " arrangements, " << threads << " threads vs 1\n";
  SceneGenerationSummary runs[2];
  const int thread_counts[2] = {threads, 1};
  for (int r = 0; r < 2; ++r) {
    SceneGenerationOptions generation;
    generation.config_path = config;
    generation.out_dir = dir.path / (r == 0 ? "timed" : "one_thread");
    generation.scenes = options.scenes;
    generation.threads = thread_counts[r];
    generation.quiet = true;
    runs[r] = GenerateScenes(generation, nullptr);
    PrintRun(r == 0 ? "timed" : "baseline, 1 thread", runs[r], /*target=*/r == 0, out);
  }
  const auto rate = [](const SceneGenerationSummary& s) {
    return s.frames_written / (s.seconds - s.setup_seconds);
  };
  out << "ratio frames/s after setup, " << threads
      << " threads / 1 thread: " << std::setprecision(2) << rate(runs[0]) / rate(runs[1]) << "\n";
  const bool identical =
      ReadTreeContents(dir.path / "timed") == ReadTreeContents(dir.path / "one_thread");
  out << "datasets byte-identical: " << (identical ? "yes" : "NO") << "\n";
  return identical ? 0 : 1;
}

}  // namespace posebench::pipelines
