#pragma once
// The Mixture-of-Gaussians cross-correlation recognizer of seed 000 (kMog6d) and its SE(3) variant,
// the Mixture of Projected Gaussians of seed 001 (kMopg). See recognizer/README.md.
//
// Frames (names carry them):
//  - model:     BOP's model frame of the object (what results are reported in).
//  - reference: the object's reference pose of seed 000: origin at the centroid of the object's
//               observed points, axes of the model frame; model_from_reference is a translation.
//  - keypoint:  a 6-DoF keypoint (recognizer/features/keypoints.h).
//  - world:     the frame of a scene's camera poses (a turntable, a SLAM map, a rig).
// An object model holds, per visual word, the mixture of reference_from_keypoint: where the word's
// keypoints sit on the object. That is the inverse of seed 000's vote keypoint_from_reference, so
// the scene (world_from_keypoint) and the model share one mixture type, and a pair of components
// gives the hypothesis world_from_reference = world_from_keypoint * keypoint_from_reference
// (algorithms.md C3).
//
// Nothing here knows about the simulator: inputs are RgbdFrame, CameraIntrinsics and camera poses.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/pose.h"
#include "core/rgbd_frame.h"
#include "recognizer/features/global_features.h"
#include "recognizer/features/keypoints.h"
#include "recognizer/features/shape_keypoints.h"
#include "recognizer/mog/correlation.h"
#include "recognizer/mog/mixture.h"
#include "recognizer/mog/modes.h"
#include "recognizer/verify/selection.h"
#include "recognizer/verify/surface.h"
#include "recognizer/verify/verification.h"
#include "recognizer/vocabulary/vocabulary.h"

namespace posebench::recognizer {

// The version of the object model file; a file of another version is refused.
// 2: the surface sample for verification.
inline constexpr std::uint32_t kObjectModelFormatVersion = 2;

struct RecognizerOptions {
  MixtureKind kind = MixtureKind::kMopg;  // mog6d (seed 000) or mopg (seed 001)
  KeypointOptions keypoints;              // SIFT and the 6-DoF lift
  double max_word_ratio = 0.8;            // a keypoint gets a word only when d1 <= ratio * d2
  MixtureOptions mixture;                 // online concatenate-then-simplify
  // Seed 001's global features (features/global_features.h): each segment's principal extents
  // vote as words of their own (after the vocabulary's) beside the keypoints. Off by default.
  bool global_features = false;
  GlobalFeatureOptions global;
  // Keypoints from shape (features/shape_keypoints.h): ISS points of the depth with SHOT's frame
  // vote as words of their own (after the global features') beside the SIFT keypoints. Off by
  // default (recognizer/README.md, "Shape keypoints": what they cost and bring).
  bool shape_keypoints = false;
  ShapeKeypointOptions shape;
  CorrelationOptions correlation;  // pruning of the cross-correlation mixture
  ModeOptions modes;               // mode finding
  // Detections of one object closer than this fraction of its extent to a better one are the same
  // instance (modes of one instance that the duplicate merge of FindModes leaves apart).
  double same_instance_fraction = 0.5;
  int max_detections_per_object = 10;  // at most this many instances of one object per scene
  // A mode is a detection when density / alpha >= this. 1 is the paper's rule (the calibrated
  // alpha); lower values report more, weaker detections (for precision-recall curves).
  double min_score = 1.0;
  // A finished object model keeps the components that stand for at least this many votes: a
  // keypoint seen in a single training view is seldom seen again, and it costs correlation time
  // and model size. 1 keeps everything.
  double min_model_votes = 1;
  // Verification (recognizer/verify, README "Verification"): when the scene's depth views are
  // given and every model has a surface sample, the best `verify_modes` modes of each candidate
  // scoring at least `verify_min_mode_score` (density / alpha) are refined by ICP and scored
  // against the depth; detections are those whose fit (the confirmed share of the predicted
  // visible surface), less the share of their inliers a better detection already explains,
  // reaches `min_fit`. min_score is then not used.
  // The hypotheses of a candidate: its modes and the `verify_starts` best start cells of the mode
  // search, unclimbed (a weak cluster of correct votes is often a cell no climb starts from). All
  // are scored cheaply (no ICP, `prescreen` tolerances); the best `verify_modes` get the full
  // refinement and score.
  bool verify = true;
  VerificationOptions verification;
  VerificationOptions prescreen = PrescreenOptions();
  int prescreen_views = 4;  // the prescreen looks at this many of the views, spread evenly
  int verify_starts = 1024;
  // After its refinement, a hypothesis is also tried turned about each principal axis of the
  // object in steps of 360 / axis_turns deg (prescreen score, over every view), and the best turn
  // refined and kept when its fit is higher: geometry cannot tell the rotation of a can or a box
  // about its axes, the color can. 0 = off.
  int axis_turns = 12;
  int verify_modes = 8;
  // Of them, at most this many within same_instance_fraction of the extent of each other (one
  // place, one instance), so that variants of one instance do not take every slot from a second
  // instance of the object elsewhere. 0 = no limit.
  int verify_per_place = 3;
  double verify_min_mode_score = 0.1;
  double min_fit = 0.5;
  int threads = 0;  // 0 = one per core; never changes the output
  void Check() const;
};

// The keypoints of one frame with their words (-1 = ambiguous, no vote).
struct FrameWords {
  FrameFeatures features;
  std::vector<int> words;  // one per keypoint
  int VotingKeypoints() const;
};

// Identifies a vocabulary: models refer to the one they were trained with (FNV-1a of the words).
std::uint64_t VocabularyChecksum(const Vocabulary& vocabulary);

// The words a model or scene holds: the vocabulary's, then the global features' when on.
int WordCount(const Vocabulary& vocabulary, const RecognizerOptions& options);

// SIFT + 6-DoF lift + word assignment of one frame, inside mask when given (CV_8U, nonzero).
// With options.global_features, the frame's segments (the mask's, else the depth's above the
// support plane) add their votes as keypoints of words vocabulary.size() + global word (their
// descriptor rows are not kept: features.descriptors covers the SIFT keypoints only).
FrameWords DescribeFrame(const RgbdFrame& frame, const Vocabulary& vocabulary,
                         const RecognizerOptions& options, const cv::Mat& mask = {});

// An object model (seed 000 sec. 2): per word, the mixture of reference_from_keypoint.
struct ObjectModel {
  int obj_id = 0;
  std::string name;
  MixtureKind kind = MixtureKind::kMopg;
  Pose model_from_reference;       // a translation to the centroid of the observed points
  double extent_m = 0;             // largest side of the observed points' bounding box
  std::vector<PoseMixture> words;  // one per vocabulary word, then one per global word
  int global_words = 0;            // the global features' words (0: off); set by LoadModelSet
  int shape_words = 0;             // the shape keypoints' words, after those (0: off); likewise
  SurfaceSample surface;           // the mesh's surface in the model frame (verification)
  int training_frames = 0;         // frames integrated
  // Distinct poses the object was trained in (resting poses, placements; 1 when unknown). Weights
  // are normalised per pose (Correlate), so adding poses does not dilute the others' scores.
  int training_poses = 1;
  int training_votes = 0;  // keypoints integrated
  // Detection threshold on the score (seed 000 sec. 2.3): alpha = kappa * complexity, kappa
  // calibrated on training data (CalibrateThresholds). 0 = not calibrated: nothing is detected.
  double alpha = 0;
  std::uint64_t vocabulary_checksum = 0;  // the vocabulary the words refer to
  // The front end it was trained with; a scene is described the same way (ApplyModelSettings).
  double max_word_ratio = 0.8;
  double sift_contrast_threshold = 0.04;

  // The model's complexity: its number of components over all words.
  int ComponentCount() const;
  int NonEmptyWords() const;
  // Bytes of the saved file (the model's size on disk).
  std::size_t FileBytes() const;
};

// Builds an object model from training views, in order (seed 000 sec. 2.1: online).
class ObjectModelBuilder {
 public:
  ObjectModelBuilder(int obj_id, std::string name, const Vocabulary& vocabulary,
                     const RecognizerOptions& options);
  // One view: its keypoints (extracted inside the object's mask), the object pose in the camera,
  // and the frame's depth and mask, whose points give the reference centroid.
  void AddView(const FrameWords& view, const Pose& cam_from_model, const cv::Mat& depth_m,
               const cv::Mat& mask, const CameraIntrinsics& intrinsics);
  int frames() const { return frames_; }
  // The model, its mixtures moved to the reference frame. The builder is spent afterwards.
  ObjectModel Finish();

 private:
  ObjectModel model_;
  RecognizerOptions options_;
  int frames_ = 0;
  Eigen::Vector3d point_sum_in_model_ = Eigen::Vector3d::Zero();
  double point_count_ = 0;
  Eigen::Vector3d min_in_model_ = Eigen::Vector3d::Constant(1e30);
  Eigen::Vector3d max_in_model_ = Eigen::Vector3d::Constant(-1e30);
};

// The scene model (seed 000 sec. 2.3): every keypoint of every frame integrated, in the world
// frame, into the mixture of its word. No segmentation.
class SceneModel {
 public:
  SceneModel(MixtureKind kind, int words, const RecognizerOptions& options);
  void AddFrame(const FrameWords& frame, const Pose& world_from_cam);
  // Forgets which words were seen recently (call after a recognition).
  void ResetRecentWords();
  int frames() const { return frames_; }
  MixtureKind kind() const { return kind_; }
  const std::vector<PoseMixture>& words() const { return words_; }
  const std::vector<char>& recent_words() const { return recent_; }
  int ComponentCount() const;

 private:
  MixtureKind kind_;
  MixtureOptions mixture_options_;
  std::vector<PoseMixture> words_;
  std::vector<char> recent_;  // words seen since the last ResetRecentWords
  int frames_ = 0;
};

struct Detection {
  int obj_id = 0;
  Pose world_from_model;
  // Verified: the fit (Verification::score, less the share explained by better detections).
  // Otherwise density / alpha (>= RecognizerOptions::min_score).
  double score = 0;
  double density = 0;     // normalised f_CC at the mode (see Recognizer::Correlate)
  double mode_score = 0;  // density / alpha
  bool verified = false;
  Verification verification;  // when verified (its pose is world_from_model)
};

// What correlating one model with a scene cost. Seconds are per calling thread (the work of one
// candidate runs on one thread), so over candidates run in parallel they add up to CPU time.
struct CorrelationCost {
  long long pairs = 0;            // component pairs of shared words
  long long evaluated_pairs = 0;  // of them, pairs whose hypothesis was built (the others
                                  // provably could not survive the pruning)
  long long hypotheses = 0;       // hypothesis components after pruning
  double correlation_s = 0;       // closed-form cross-correlation and pruning
  double modes_s = 0;             // mode finding
  double prescreen_s = 0;         // the cheap score of the hypotheses (when verifying)
  void Add(const CorrelationCost& other) {
    pairs += other.pairs;
    evaluated_pairs += other.evaluated_pairs;
    hypotheses += other.hypotheses;
    correlation_s += other.correlation_s;
    modes_s += other.modes_s;
    prescreen_s += other.prescreen_s;
  }
};

// Figures of one recognition, for timing and cost reports.
struct RecognitionStats {
  int candidates = 0;    // models with a non-empty mixture in a recently seen word
  CorrelationCost cost;  // summed over candidates (CPU seconds when candidates run in parallel)
  int verified = 0;      // hypotheses refined and scored
  double verification_s = 0;  // CPU seconds of it
  double seconds = 0;         // wall time of the whole recognition
};

// A voting keypoint of a scene frame in the world, kept for learning from the scene's detections.
struct SceneKeypoint {
  std::size_t frame = 0;  // index of its frame among the scene's views (DepthView order)
  int word = 0;
  Pose world_from_keypoint;
  Matrix6d covariance_in_keypoint = Matrix6d::Identity();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};
// Appends the keypoints of `frame` that have a word, placed by world_from_cam.
void AppendSceneKeypoints(const FrameWords& frame, const Pose& world_from_cam,
                          std::size_t frame_index, std::vector<SceneKeypoint>* keypoints);

// Incremental learning (seed 000's title; seed 001 improves "both object and scene models
// online"): confirmed detections are folded back into their object models.
struct LearnOptions {
  // Only verified detections whose fit reaches this are learned from: a wrong detection learned
  // would teach the model the clutter (true fits on the YCB clutter 0.62-0.93, recognizer/README).
  double min_fit = 0.7;
  void Check() const;  // throws InputError naming the field
};
struct LearnedDetection {
  int obj_id = 0;
  int votes = 0;  // keypoints added to its model
};

class Recognizer {
 public:
  Recognizer(std::vector<ObjectModel> models, RecognizerOptions options);
  // Not copyable: objects_ points into models_ (a move keeps the vector's storage).
  Recognizer(const Recognizer&) = delete;
  Recognizer& operator=(const Recognizer&) = delete;
  Recognizer(Recognizer&&) = default;
  Recognizer& operator=(Recognizer&&) = default;
  const std::vector<ObjectModel>& models() const { return models_; }
  const RecognizerOptions& options() const { return options_; }

  // The candidates (seed 000 sec. 2.3): models with a non-empty mixture for a recent word.
  std::vector<int> Candidates(const SceneModel& scene) const;  // indexes into models()
  // Modes of the cross-correlation of one model with the scene, best first, with their
  // normalised density (weights divided by the model's training frames per pose and the frames of
  // the scene, so scores do not grow with the length of either sequence nor shrink with the
  // number of poses trained). Thresholds not applied.
  // `cost`, when given, is added to.
  // `starts`, when given, receives the world_from_reference of the best `max_starts` start cells
  // of the mode search (RankedStarts, modes.h), unclimbed: weak clusters the climbs leave.
  std::vector<Mode> Correlate(const ObjectModel& model, const SceneModel& scene,
                              CorrelationCost* cost = nullptr, std::vector<Pose>* starts = nullptr,
                              int max_starts = 0) const;
  // Detections of every candidate whose score passes its threshold, best first; several per
  // object when several modes pass (several instances).
  // With `views` (the scene's depth images and camera poses, world as in the scene model) and
  // options().verify, the detections are verified and refined (see RecognizerOptions::verify).
  std::vector<Detection> Recognize(const SceneModel& scene, std::span<const DepthView> views,
                                   RecognitionStats* stats = nullptr) const;
  std::vector<Detection> Recognize(const SceneModel& scene,
                                   RecognitionStats* stats = nullptr) const {
    return Recognize(scene, {}, stats);
  }
  // Whether Recognize verifies when given views: verify is on and every model has a surface.
  bool Verifies() const;
  // world_from_model of a mode of Correlate (modes are world_from_reference).
  static Pose WorldFromModel(const ObjectModel& model, const Mode& mode);

  // A new object for the running recognizer (learned online, e.g. by ObjectModelBuilder from
  // frames with masks and camera poses). Throws InputError when it is another method or front end
  // than the models held, was made with another vocabulary, or its obj_id is taken.
  void AddModel(ObjectModel model);
  // Folds a scene's confirmed detections into their models (LearnOptions). A keypoint belongs to
  // the first of `detections` (best first, as Recognize returns them) that is verified, fits at
  // least options.min_fit and whose verification confirmed the keypoint's 4 x 4 px cell or one
  // next to it; if the keypoint also lies on the model's surface (within its sample spacing plus
  // 5 mm) it is added to that model's mixture of its word as reference_from_keypoint, a vote
  // like a training view's. The scene counts as one more training pose of views.size() frames
  // (Correlate's normalisation), and alpha keeps its kappa (alpha / complexity). `keypoints` and
  // `views` are those of the scene the detections came from. Not thread-safe with Recognize.
  std::vector<LearnedDetection> Learn(std::span<const Detection> detections,
                                      std::span<const SceneKeypoint> keypoints,
                                      std::span<const DepthView> views,
                                      const LearnOptions& options);

 private:
  void RebuildObjects();  // objects_ from models_

  std::vector<ObjectModel> models_;
  RecognizerOptions options_;
  std::vector<VerifiedObject> objects_;  // one per model, pointing into models_
  SelectionOptions selection_;           // options_'s verification settings
};

// Held-out training views of one object for threshold calibration, integrated into one scene
// model (world = the object's model frame), as the recognizer meets objects: over a few views.
struct CalibrationScene {
  int model_index = 0;  // the object it shows (index into models)
  std::vector<FrameWords> views;
  std::vector<Pose> cam_from_model;  // one per view
};
struct CalibrationSummary {
  double kappa = 0;  // alpha_i = kappa * ComponentCount_i
  int true_scores = 0, false_scores = 0;
  double true_q10 = 0, false_q99 = 0;  // of score / complexity
  double train_true_positive_rate = 0, train_false_positive_rate = 0;
};
// kappa from the calibration's true and false scores (each score / complexity). Where the true
// scores' 10 % quantile lies above the false scores' 99 % quantile, their geometric mean; where
// they overlap, the threshold of best Youden's J = TPR - FPR among the observed scores and the two
// quantiles, within [q10 true, q99 false]. The threshold so moves continuously as the two
// distributions come to overlap (unrestricted, J's best can jump far: a 1.7 % shift of q10 once
// lowered kappa by 30 %). Half q10 of the true scores when there are no false scores; the
// largest false score when there are no true ones (0 when there is neither).
double ThresholdFromScores(const std::vector<double>& true_scores,
                           const std::vector<double>& false_scores);

// Sets every model's alpha (seed 000 sec. 2.3: proportional to the model's complexity). Each
// calibration scene is correlated with every model; the best mode of the right model within
// (2 cm, 15 deg) of the truth is a true score, the best other mode of each model a false score
// (all divided by the model's complexity); kappa separates them (see recognizer/README.md).
CalibrationSummary CalibrateThresholds(std::vector<ObjectModel>* models,
                                       const std::vector<CalibrationScene>& scenes,
                                       const RecognizerOptions& options);

// Options for recognizing with these models: the method and the front-end settings they were
// trained with. Throws InputError when models disagree on them.
RecognizerOptions ApplyModelSettings(const std::vector<ObjectModel>& models,
                                     RecognizerOptions options);

// Drops the components of fewest votes (ties: the later word, the later component) until the
// model's file fits in max_bytes; 0 = no limit. Returns how many were dropped. A model whose
// surface and headers alone exceed the budget keeps no component.
int LimitModelBytes(ObjectModel* model, std::size_t max_bytes);

// Object model files: one per object, `obj_{obj_id:06d}.pbmodel` in a models folder, with the
// vocabulary beside them as `vocabulary.pbvocab`.
void SaveObjectModel(const ObjectModel& model, const std::filesystem::path& path);
ObjectModel LoadObjectModel(const std::filesystem::path& path);
std::filesystem::path ObjectModelPath(const std::filesystem::path& models_dir, int obj_id);
std::filesystem::path VocabularyPathIn(const std::filesystem::path& models_dir);
// Every model of a folder, sorted by obj_id, checked against the folder's vocabulary. Throws
// InputError when the folder has no models or a file is another version, corrupt or made with
// another vocabulary.
struct ModelSet {
  Vocabulary vocabulary;
  std::vector<ObjectModel> models;
};
ModelSet LoadModelSet(const std::filesystem::path& models_dir);

}  // namespace posebench::recognizer
