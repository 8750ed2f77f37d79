#pragma once
// The suite file of `posebench run` (format and meaning: scenes/SUITES.md), read and validated
// before any stage runs. Internal to pipelines/suites/.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace posebench::pipelines::internal {

struct TurntableSection {
  std::vector<double> elevations_deg = {30, 60};
  std::vector<std::string> placements = {"upright"};  // TurntableOptions::placements
  int sphere_orientations = 8;                        // TurntableOptions::sphere_orientations
  int frames_per_rev = 36;
  double distance_m = 0.8;
  std::uint64_t seed = 0;
  std::string sensor = "kinect_v1";
  std::string background = "none";
  // TurntableOptions::environment; a path in the suite file is relative to its folder.
  std::string environment = "room";
  bool random_lights = false;  // TurntableOptions::random_lights
};

// How a recognizer runs on the test scenes: the test section's keys, which an entry of
// "recognizers" may override for itself.
struct RecognizeSettings {
  int recognize_every = 0;
  double min_score = 1.0;  // posebench recognize --min-score (used with verify false)
  bool verify = true;      // posebench recognize --no-verify when false
  double min_fit = 0;      // posebench recognize --min-fit, 0 = its default
  bool single_frame = false;
  bool learn = false;  // posebench recognize --learn (MoG methods, verified)
};

struct Threshold {
  std::string key;
  double limit = 0;
};

struct RecognizerSection {
  // The suffix of its stage folders (models_NAME, results_NAME, ...) with "recognizers"; empty
  // for the one "recognizer" section (folders models, results, ...).
  std::string name;
  std::string method = "mopg";
  // An external recognizer (posebench recognize --command), run in the suite's folder: it
  // trains nothing.
  std::string command;
  double word_ratio = 1.0;  // the defaults of posebench train
  double sift_contrast = 0.04;
  double min_votes = 2;  // posebench train --min-votes
  int calibration_every = 9;
  int calibrate_scenes = -1;         // posebench train --calibrate-scenes (-1: the method's)
  double calibrate_precision = 0.9;  // posebench train --calibrate-precision
  bool shape_keypoints = false;      // posebench train --shape-keypoints (MoG methods)
  std::string tang_geometry = "reconstructed";  // posebench train --tang-geometry (tang)
  double liu_radius_fraction = 1.0 / 3;         // posebench train --liu-radius-fraction (liu)
  RecognizeSettings recognize;                  // the test section's, overridden by the entry's
  std::vector<Threshold> thresholds;            // the suite's, or the entry's own
  // Whether posebench trains it (not a command) and whether compare-models runs it (MoG).
  bool Trained() const { return command.empty(); }
  bool Mog() const { return command.empty() && (method == "mopg" || method == "mog6d"); }
  // "mopg" (the name, or the method for the single section): how the gate table names it.
  std::string Label() const { return name.empty() ? (command.empty() ? method : "command") : name; }
  // Its stage folder: stage alone for the single section, stage_NAME otherwise.
  std::string Stage(const std::string& stage) const {
    return name.empty() ? stage : stage + "_" + name;
  }
};

struct TestSection {
  std::filesystem::path scene_file;  // resolved against the suite's folder
  int scenes = 1;
  std::optional<std::uint64_t> seed;  // none = the scene file's
  RecognizeSettings recognize;
  bool vsd = true;
  int overlays = 6;
  // "occlusion": the test frames are `posebench occlusion`'s sweep of the scene file's target
  // (per_bin frames in each 10 % visibility bin) instead of posebench scene's arrangements.
  int occlusion_per_bin = 0;  // 0 = arrangements
  int occlusion_max_candidates = 4000;
};

struct CompareSection {
  int every = 5;
  std::uint64_t seed = 0;            // the random rigid transforms
  std::uint64_t turntable_seed = 0;  // the second sequences' noise and textures
  double start_angle_deg = 0;        // their first turntable angle
  double max_translation_m = 0.5;
};

struct Suite {
  std::filesystem::path file;
  nlohmann::json raw;  // the parsed file: its sections go into the stamps verbatim
  std::vector<std::filesystem::path> mesh_paths;  // objects[k] = obj_id k + 1, absolute
  std::vector<std::string> object_names;
  double mesh_scale = 1.0;
  TurntableSection turntable;
  // One entry for the "recognizer" section (name empty), one per entry of "recognizers".
  std::vector<RecognizerSection> recognizers;
  bool side_by_side = false;  // "recognizers": the peers stage compares them on one page
  std::optional<TestSection> test;
  std::optional<CompareSection> compare;
  double debug_offset_m = 0;
  bool debug_oracle = false;
  nlohmann::json derived_scene;  // the test scene file with the suite's object order (with "test")
};

// What each threshold bounds: the suite key, the figure's name, min or max, and which section
// computes it.
struct ThresholdSpec {
  const char* key;
  const char* figure;
  bool is_minimum;
  bool from_compare;  // else from the test scenes' evaluation
};
inline constexpr ThresholdSpec kThresholds[] = {
    {"min_ar_bop19", "BOP19 average recall", true, false},
    {"min_ar_vsd", "AR VSD", true, false},
    {"min_ar_mssd", "AR MSSD", true, false},
    {"min_ar_mspd", "AR MSPD", true, false},
    {"min_precision_adds_0.1", "precision ADD(-S) < 0.1 d", true, false},
    {"min_recall_adds_0.1", "recall ADD(-S) < 0.1 d", true, false},
    {"min_f1_adds_0.1", "F1 ADD(-S) < 0.1 d", true, false},
    {"min_precision_adds_0.15", "precision ADD(-S) < 0.15 d", true, false},
    {"min_recall_adds_0.15", "recall ADD(-S) < 0.15 d", true, false},
    {"min_f1_adds_0.15", "F1 ADD(-S) < 0.15 d", true, false},
    {"min_recognition_rate", "recognition rate (scenes)", true, false},
    {"max_median_rot_err_deg", "median rotation error, deg", false, false},
    {"max_median_trans_err_m", "median translation error, m", false, false},
    {"min_share_under_5cm_10deg", "share under 5 cm and 10 deg", true, false},
    {"min_compare_recognition_rate", "recognition rate (compare-models)", true, true},
    {"max_compare_median_rot_err_deg", "compare median rotation error, deg", false, true},
    {"max_compare_median_trans_err_m", "compare median translation error, m", false, true},
};

// The entry of kThresholds of that key, or nullptr.
const ThresholdSpec* FindThreshold(const std::string& key);

// Reads and validates the suite file (and, with "test", its scene file and meshes) and derives
// the test scene file; notes (a scene file object the suite leaves out) go to `notes`. Bad input
// throws InputError "<suite>: <key path>: <reason>".
Suite LoadSuite(const std::filesystem::path& path, std::ostream& notes);

}  // namespace posebench::pipelines::internal
