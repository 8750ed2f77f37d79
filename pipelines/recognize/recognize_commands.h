#pragma once
// `posebench train`, `posebench recognize` and `posebench compare-models`: the MoG recognizer
// (recognizer/) run on BOP datasets. Reading datasets is orchestration and lives here, so that
// recognizer/ only sees RgbdFrames and poses.

#include <cstdint>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

namespace posebench::tools {

// The vocabulary shipped with the project (POSEBENCH_VOCABULARY overrides it).
std::filesystem::path DefaultVocabularyPath();

struct TrainOptions {
  std::filesystem::path data_dir;    // a BOP dataset written by `posebench turntable`
  std::filesystem::path out_dir;     // the models folder
  std::string method = "mopg";       // mog6d (seed 000) | mopg (seed 001)
  std::filesystem::path vocabulary;  // empty = DefaultVocabularyPath()
  std::string split = "train";       // the split holding the training sequences
  bool use_noisy_poses = false;      // camera poses from posebench.json's perturbed trajectory
  double word_ratio = 0.8;           // a keypoint votes when its nearest word is d1 <= ratio * d2
  double sift_contrast_threshold = 0.04;  // SIFT's contrast threshold (OpenCV default 0.04)
  double min_votes = 1;              // components of fewer votes are dropped from the models
  int calibration_every = 9;         // one frame in this many is held out to calibrate alpha
  int calibration_views = 4;         // held-out frames (consecutive) per calibration scene
  std::vector<int> obj_ids;          // objects to train (empty = all of models_info.json)
  int threads = 0;                   // 0 = one per core; never changes the output
  bool overwrite = false;            // allow a non-empty out_dir
  bool quiet = false;                // no progress bar
  void Check() const;
};
struct TrainSummary {
  int objects = 0, frames = 0, calibration_frames = 0;
  // Keypoints of the training frames: SIFT detections inside the masks, the drops of the 6-DoF
  // lift, the ambiguous word assignments, and the votes that remain.
  long long detected = 0, dropped_no_depth = 0, dropped_grazing = 0, dropped_edge = 0;
  long long ambiguous = 0, votes = 0;
  double seconds = 0;       // wall time of reading, features and integration (not calibration)
  double calibration_seconds = 0;
  double FramesPerSecond() const { return seconds > 0 ? frames / seconds : 0; }
};
TrainSummary RunTrain(const TrainOptions& options, std::ostream* log);

struct RecognizeOptions {
  std::filesystem::path models_dir;  // from posebench train
  std::filesystem::path data_dir;    // a BOP dataset (any split)
  std::filesystem::path out_csv;     // BOP results CSV
  std::string split = "test";
  // 0: recognize once, after the last frame of a scene, and report those detections in every
  // image of it (the scene model's best answer). N >= 1: online, after every N frames; each image
  // gets the latest detections (none before the first recognition).
  int recognize_every = 0;
  bool single_frame = false;         // every frame its own scene (no camera poses needed)
  std::vector<int> scene_ids;        // empty = all scenes of the split
  std::vector<int> obj_ids;          // models to use (empty = every model of the folder)
  double min_score = 1.0;            // report modes with density / alpha >= this (1 = alpha)
  int max_hypotheses = 0;            // kept after the correlation of each model, 0 = default
  int threads = 0;
  bool quiet = false;
  void Check() const;
};
struct RecognizeSummary {
  int scenes = 0, images = 0, detections = 0;
  double seconds = 0;
  double mean_recognition_ms = 0;  // the Recognize call alone, per call
};
RecognizeSummary RunRecognize(const RecognizeOptions& options, std::ostream* log);

// posebench bench recognize: the Recognize call alone on the scene models of a BOP dataset (each
// built once from all its frames), against every model of a folder and, as the baseline in the
// same run, against the first `subset` of them (by obj_id). Calls alternate between the two sets,
// `repeats` rounds over the scenes; medians are printed.
struct RecognizeBenchmarkOptions {
  std::filesystem::path models_dir;  // from posebench train
  std::filesystem::path data_dir;    // a BOP dataset with camera poses
  std::string split = "test";
  int subset = 10;                   // models of the baseline, >= 1
  int repeats = 5;                   // rounds over the scenes, >= 1
  int threads = 0;                   // 0 = one per core
  void Check() const;
};
int RunRecognizeBenchmark(const RecognizeBenchmarkOptions& options, std::ostream& out);

// Seed 000 sec. 3.2: evaluation models (one frame in `every` of a second sequence of each object,
// moved by a random rigid transform) compared with every trained model.
struct CompareModelsOptions {
  std::filesystem::path models_dir;  // trained on the first sequences
  std::filesystem::path data_dir;    // the second sequences (another seed, shifted start angle)
  std::string split = "train";
  int every = 5;                     // one frame in this many builds the evaluation model
  std::uint64_t seed = 0;            // the random rigid transforms
  double max_translation_m = 0.5;    // their translation, uniform in [-max, max]^3
  std::filesystem::path out_json;    // optional: the figures as JSON
  int max_hypotheses = 0;            // kept after the correlation of each model, 0 = default
  int threads = 0;
  bool quiet = false;
  void Check() const;
};
struct CompareModelsSummary {
  int trials = 0, correct = 0;
  double recognition_rate = 0;
  double median_translation_error_m = 0, median_rotation_error_deg = 0;
};
CompareModelsSummary RunCompareModels(const CompareModelsOptions& options, std::ostream& out);

}  // namespace posebench::tools
