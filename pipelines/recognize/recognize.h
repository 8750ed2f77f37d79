#pragma once
// `posebench recognize`: the trained objects detected and localized in every scene of a BOP
// dataset, written as a BOP results CSV (and its stage timing), by the method of the models folder
// (pipelines/recognize/methods.h). The flags of the verification (min_fit, verify_modes) apply to
// every method; those marked "MoG" are settings of mopg/mog6d only, "ppf" of ppf only.

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

namespace posebench::pipelines {

struct RecognizeOptions {
  std::filesystem::path models_dir;  // from posebench train
  // Instead of a models folder: an external program run on the dataset (external.h).
  std::string command;
  std::filesystem::path command_dir;  // where it runs (empty = the current folder)
  std::filesystem::path data_dir;     // a BOP dataset (any split)
  std::filesystem::path out_csv;      // BOP results CSV
  std::string split = "test";
  // 0: recognize once, after the last frame of a scene, and report those detections in every
  // image of it (the scene model's best answer). N >= 1: online, after every N frames; each image
  // gets the latest detections (none before the first recognition).
  int recognize_every = 0;
  bool single_frame = false;   // every frame its own scene (no camera poses needed)
  std::vector<int> scene_ids;  // empty = all scenes of the split
  std::vector<int> obj_ids;    // models to use (empty = every model of the folder)
  double min_score = 1.0;      // without verification: report modes with density / alpha >= this
  // Verification against the scene's depth (recognizer/README.md "Verification"); off gives the
  // seed papers' rule (modes thresholded by min_score).
  bool verify = true;
  double min_fit = -1;         // verified detections' fit threshold, < 0 = the recognizer's default
  int verify_modes = 0;        // modes verified per object, 0 = the recognizer's default
  int verify_per_place = -1;   // of them, at most this many per place (0 = no limit, < 0 = default)
  int verify_starts = -1;      // unclimbed start cells prescreened per object, < 0 = default
  double min_mode_score = -1;  // modes verified need density / alpha >= this, < 0 = default
  int max_hypotheses = 0;      // kept after the correlation of each model, 0 = default
  int ppf_frames = 0;          // ppf: frames of a scene that vote (spread evenly), 0 = default
  // liu: scene keypoints per voting frame (0 = default 4096), their sampling ("" = fps, or
  // random), voting frames of a scene (0 = default 4).
  int liu_keypoints = 0;
  std::string liu_sampling;
  int liu_frames = 0;
  // MoG: incremental learning (recognizer::Recognizer::Learn): after each scene's last
  // recognition, its verified detections fitting at least learn_min_fit (< 0: the default 0.7)
  // are folded into the models, which the next scenes use (scenes run in the given order).
  // learned_models_dir, when set, receives the models as they are at the end.
  bool learn = false;
  double learn_min_fit = -1;
  std::filesystem::path learned_models_dir;
  int threads = 0;
  bool quiet = false;
  void Check() const;
};
struct RecognizeSummary {
  int scenes = 0, images = 0, detections = 0;
  double seconds = 0;
  double mean_recognition_ms = 0;                 // the Recognize call alone, per call
  int learned_detections = 0, learned_votes = 0;  // with learn
};
RecognizeSummary RunRecognize(const RecognizeOptions& options, std::ostream* log);

}  // namespace posebench::pipelines
