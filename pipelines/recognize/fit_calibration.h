#pragma once
// The verification's fit threshold (min_fit) calibrated in clutter at training time (issue 20):
// the harness renders cluttered scenes of the training meshes themselves (posebench make-scene's
// drops and cameras, a seed of its own), recognizes them with the new models at a low fit floor,
// grades the detections against the exact ground truth and keeps, separately for fused scenes and
// single frames, the threshold that finds the most instances at the target precision. The result
// goes into models.json ("fit_calibration"); `recognize` uses it when --min-fit is not given.
// Why and what it changes: recognizer/README.md, "Fit threshold calibrated in clutter".

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <vector>

namespace posebench::pipelines {

struct FitCalibrationOptions {
  static constexpr int kDefaultScenes = 2;
  // Arrangements of the training meshes; 0 = no calibration; < 0 = the method's default
  // (kDefaultScenes for mopg, mog6d and liu, 0 for ppf, whose single frames are slow to recognize:
  // calibrating would take it far past its 2 s of training per object).
  int scenes = -1;
  std::uint64_t seed = 0;         // of their drops (derived from the training seed by train)
  double target_precision = 0.9;  // ADD(-S) < 0.1 d precision the threshold must keep (issue 20)
  double floor_fit = 0.25;        // recognition keeps fits down to this; thresholds >= it
  int threads = 0;
  void Check() const;  // throws InputError("--calibrate-scenes: ...")
};

// Calibrates the models folder `models_dir` (trained from the turntable dataset `data_dir`, whose
// meshes it renders) and writes its "fit_calibration" into models_dir/models.json.
void CalibrateFitInClutter(const std::filesystem::path& data_dir,
                           const std::filesystem::path& models_dir,
                           const FitCalibrationOptions& options, std::ostream* log);

// The calibrated threshold of a models folder for single frames or fused scenes; nullopt when the
// folder was not calibrated (older folders, --calibrate-scenes 0) or calibration found none.
std::optional<double> CalibratedMinFit(const std::filesystem::path& models_dir, bool single_frame);

namespace internal {
// One point of evaluate's precision-recall curve over the score (metrics.json).
struct ScoredPoint {
  double score = 0, precision = 0, recall = 0;
};
struct FitThreshold {
  double min_fit = -1;  // < 0: no point reaches the target precision
  double precision = 0, recall = 0;
};
// The threshold that keeps the most instances at the target precision: among the points whose
// precision is above it with some confidence (PrecisionLowerBound of the estimates kept there:
// a few calibration scenes give a precision measured on a few hundred estimates at most, and a
// threshold chosen right at the target missed it in the test scenes, YCB single frames 0.887),
// the one of the highest recall (ties: the higher score); the threshold sits halfway between its
// score and the next lower one (at least floor_fit), so that a fit a little lower at test time
// still counts.
// The lower end of Wilson's score interval (one standard deviation) of a precision measured on
// `estimates` estimates.
double PrecisionLowerBound(double precision, int estimates);
FitThreshold ChooseFitThreshold(const std::vector<ScoredPoint>& points, double target_precision,
                                double floor_fit);
}  // namespace internal

}  // namespace posebench::pipelines
