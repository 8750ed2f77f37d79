#pragma once
// Matching pose estimates to ground truth and the scores of the BOP Challenge 2019
// (bop_toolkit scripts/eval_calc_errors.py, eval_calc_scores.py, eval_bop19_pose.py,
// bop_toolkit_lib/pose_matching.py, score.py). The rules, as bop_toolkit applies them:
//
//  1. Valid ground truth: an instance is a target when visib_fract >= visib_gt_min (0.1). Other
//     instances are neither counted nor matched (eval_calc_scores.py, scene_gt_valid).
//  2. Top estimates (n_top = -1): for each image and object, only the k estimates of highest
//     score are evaluated, k = number of valid instances of that object in that image
//     (eval_calc_errors.py with test_targets_bop19's inst_count). Sorting is stable: equal scores
//     keep the order of the results file.
//  3. Greedy matching (pose_matching.match_poses): per image and object, estimates in order of
//     decreasing score; each takes, among the valid instances of its object not matched yet, the
//     one with the lowest error, if that error is strictly below the threshold (ties: the lower
//     gt_id). Each instance is matched at most once, each estimate at most once.
//  4. Errors are normalised before thresholding (eval_calc_scores.py): MSSD, ADD, ADD-S by the
//     object diameter; MSPD times 640 / image width; VSD is already normalised (taus are
//     fractions of the diameter); re in degrees and te in meters are not normalised.
//  5. Recall at a threshold = matched valid instances / valid instances, over the whole set
//     (score.calc_localization_scores 'recall'). Average recall (AR) of an error = mean of the
//     recalls over its thresholds (for VSD, over every tau and every threshold: 10 x 10).
//     BOP AR = mean of AR_VSD, AR_MSSD, AR_MSPD.
//
// Detection precision / recall for ADD(-S) < k * diameter (our addition, not a BOP score):
// all estimates count (no top-k), matched per image and object as in 3. against every instance;
// an estimate matched to an instance below visib_gt_min is ignored (neither TP nor FP), as
// score.calc_pose_detection_scores with ignore_object_visible_less_than_visib_gt_min. Objects
// with symmetries in models_info use ADD-S, others ADD.

#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/bop/bop_dataset.h"
#include "core/bop/results_csv.h"
#include "core/camera.h"
#include "core/pose.h"
#include "eval/pose_error.h"

namespace posebench::eval {

// BOP 2019's minimum visible fraction of a target instance.
inline constexpr double kBopVisibGtMin = 0.1;

// One annotated instance (scene_gt.json + scene_gt_info.json).
struct GtInstance {
  int scene_id = 0;
  int im_id = 0;
  int gt_id = 0;  // index in the image's scene_gt list
  int obj_id = 0;
  Pose cam_from_model;
  double visib_fract = 1;
};

// The instances of a scene, in (im_id, gt_id) order. visib_fract comes from scene_gt_info; it is
// 1 for every instance of an image that has no gt_info (a dataset without scene_gt_info.json).
std::vector<GtInstance> GtInstancesOfScene(const BopScene& scene);

enum class ErrorType {
  kVsd,        // per tau, already a fraction
  kMssd,       // / diameter
  kMspd,       // * 640 / width
  kAdd,        // / diameter
  kAddS,       // / diameter
  kAddOrAddS,  // ADD-S for objects with symmetries, else ADD; / diameter
  kRe,         // degrees
  kTe,         // meters
};
std::string ErrorTypeName(ErrorType type);  // "vsd", "mssd", "mspd", "add", "adi", "ad", "re", "te"

// The errors of one estimate with respect to one instance of the same object in the same image.
struct PairErrors {
  int est_index = 0;  // into ErrorTable::estimates
  int gt_index = 0;   // into ErrorTable::gts
  double re_deg = 0;
  double te_m = 0;
  double add_m = 0;
  double adds_m = 0;
  double mssd_m = 0;
  double mspd_px = 0;       // in the image's pixels, unscaled
  std::vector<double> vsd;  // one per ErrorTable::vsd_taus; empty when not computed
  // Normalisation constants, so the table alone is enough for scoring.
  double diameter_m = 0;
  int image_width_px = 640;
  bool symmetric = false;  // the object has discrete or continuous symmetries
};

// Every error needed for scoring: one row per (estimate, instance of its object in its image).
struct ErrorTable {
  std::vector<BopResult> estimates;  // as given (all of them, matched or not)
  std::vector<GtInstance> gts;
  std::vector<PairErrors> pairs;  // grouped by estimate, in estimate order, then gt order
  std::vector<double> vsd_taus;   // fractions of the diameter, when VSD was computed
  double visib_gt_min = kBopVisibGtMin;
};

// The error of a pair normalised as eval_calc_scores.py does (rule 4); NaN when the pair has no
// such error (VSD not computed). vsd_tau_index selects the tau for kVsd.
double NormalizedError(const PairErrors& pair, ErrorType type, int vsd_tau_index = 0);

// VSD of one pair: the caller renders the model alone at both poses (and reads the scene depth)
// and returns VsdNormalized(..., kBopVsdDeltaM, diameter, taus) - one error per tau.
using VsdFunction = std::function<std::vector<double>(
    const BopResult& estimate, const GtInstance& gt, std::span<const double> taus_fraction)>;
// Intrinsics of an image (K and the width that MSPD is scaled by).
using IntrinsicsFunction = std::function<CameraIntrinsics(int scene_id, int im_id)>;

struct ErrorTableOptions {
  double max_sym_disc_step = kBopMaxSymDiscStep;  // continuous symmetry discretisation (> 0)
  double visib_gt_min = kBopVisibGtMin;           // minimum visib_fract of a valid instance, [0, 1]
  std::vector<double> vsd_taus = BopVsdTaus();    // fractions of the diameter (non-empty for VSD)
  // VSD (the renders) only for the estimates that BOP scores: true = the top-k of rule 2;
  // false = every pair. The point errors are always computed for every pair.
  bool vsd_top_k_only = true;
  // Throws InputError naming the field when a value is impossible.
  void Check() const;
};

// Computes the errors of every estimate with respect to every instance of its object in its
// image. models_info and model_points_m must hold every obj_id of the estimates that has an
// instance (CheckError otherwise; tools check the results against the dataset first). vsd may be
// empty: no VSD then.
ErrorTable ComputeErrorTable(std::span<const GtInstance> gts, std::span<const BopResult> estimates,
                             const std::map<int, BopModelInfo>& models_info,
                             const std::map<int, std::vector<Eigen::Vector3d>>& model_points_m,
                             const IntrinsicsFunction& intrinsics, const VsdFunction& vsd = {},
                             const ErrorTableOptions& options = {});

struct MatchingOptions {
  // Estimates per image and object: -1 = as many as valid instances (BOP 2019), 0 = all, k = k.
  int n_top = -1;
};

// The match of one instance (pose_matching.match_poses_scene's record).
struct GtMatch {
  int gt_index = 0;    // into ErrorTable::gts
  bool valid = false;  // visib_fract >= visib_gt_min
  int est_index = -1;  // into ErrorTable::estimates; -1 when unmatched
  double error = -1;   // normalised error of the match; -1 when unmatched
};

// Rules 1-3 for one error type and threshold (normalised units of rule 4). One GtMatch per gt,
// in ErrorTable::gts order.
std::vector<GtMatch> MatchPoses(const ErrorTable& table, ErrorType type, double threshold,
                                int vsd_tau_index = 0, const MatchingOptions& options = {});

// Recall of rule 5 from the matches: matched valid / valid, 0 when there is no valid instance.
double Recall(std::span<const GtMatch> matches);

// Recalls of one error type over its thresholds and their mean (rule 5).
struct AverageRecall {
  ErrorType type = ErrorType::kMssd;
  std::vector<double> thresholds;  // normalised units
  std::vector<double> taus;        // VSD only: recalls are tau-major (tau 0 x thresholds, ...)
  std::vector<double> recalls;
  double average_recall = 0;                 // mean of recalls
  std::map<int, double> obj_average_recall;  // the same per object (mean of per-object recalls)
  int valid_gt_count = 0;
};
AverageRecall ComputeAverageRecall(const ErrorTable& table, ErrorType type,
                                   std::span<const double> thresholds,
                                   const MatchingOptions& options = {});

// BOP 2019's three average recalls with its thresholds and their mean. When the table has no
// VSD, vsd is nullopt and ar is the mean of MSSD and MSPD only (say so when reporting).
struct Bop19Scores {
  std::optional<AverageRecall> vsd;
  AverageRecall mssd;
  AverageRecall mspd;
  double ar = 0;
};
Bop19Scores ComputeBop19Scores(const ErrorTable& table);

// Detection scores for ADD(-S) < k * diameter (see the top of this file).
struct DetectionScores {
  double k = 0.1;  // threshold as a fraction of the diameter
  int true_positives = 0;
  int false_positives = 0;
  int false_negatives = 0;  // valid instances left unmatched
  int ignored = 0;          // estimates matched to instances below visib_gt_min
  double precision = 0;     // TP / (TP + FP), 0 when there is no estimate
  double recall = 0;        // TP / valid instances, 0 when there is none
  double f1 = 0;            // 2 P R / (P + R), 0 when both are 0
};
DetectionScores ComputeAddDetectionScores(const ErrorTable& table, double k);
// Its matching: rule 3 for ADD(-S) < k * diameter over every estimate (no top-k) and every
// instance, valid or not. One GtMatch per gt, in ErrorTable::gts order.
std::vector<GtMatch> MatchAddDetections(const ErrorTable& table, double k);

}  // namespace posebench::eval
