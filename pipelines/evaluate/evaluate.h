#pragma once
// posebench evaluate: a BOP results CSV against the ground truth of a BOP dataset. Prints a
// summary table and writes, into REPORT_DIR:
//   metrics.json            every figure, overall and per object (see RunEvaluate)
//   confusion_matrix.png, rotation_error_hist.png, translation_error_hist.png,
//   recall_vs_visib.png, precision_recall.png
//   overlays/scene_SSSSSS_im_IIIIII.png   each estimate's model over the RGB, green = correct
//   report.html             offline (relative image paths, no scripts, no network)
//
// Definitions (BOP ones from eval/, see its README.md):
//  - BOP 2019 AR = mean of AR_VSD, AR_MSSD, AR_MSPD. VSD needs the model rendered alone at both
//    poses: here by our ray caster (exact Z, the "ideal" sensor profile). With --no-vsd, AR is the
//    mean of MSSD and MSPD and ar_vsd is NaN (null in metrics.json).
//  - Detection (LineMOD rule): an estimate is correct when ADD(-S) < k * diameter, k = 0.1 and
//    0.15; greedy matching by score per image and object (ComputeAddDetectionScores).
//  - Precision-recall curve: the estimates in decreasing score, each point the precision and
//    recall of the estimates scoring at least that score, at k = 0.1 (one matching for all).
//  - Instance recognition: for each ground-truth instance, the highest-scoring estimate in its
//    image (of any object) whose translation is within 0.1 * diameter of the instance's is what
//    it was "recognized as"; none = miss. Recognition rate = instances recognized as their own
//    obj_id / valid instances (visib_fract >= 0.1); the confusion matrix counts valid instances.
//  - Occlusion: ADD(-S) 0.1 d recall and recognition rate of all instances in visib_fract bins of
//    10 %.
//  - Errors: histograms of rotation and translation errors of correct (0.1 d) detections. The
//    medians and the share under 5 cm and 10 degrees are over the valid instances' associated
//    estimates (greedy by score, lowest ADD(-S), no threshold), so a uniformly bad recognizer
//    still gets finite, telling medians; the share counts instances without an estimate as
//    failures.
//  - Timing: bop_toolkit's mean time per image from the CSV's time column (-1 unknown).
//
// Determinism: nothing depends on the thread count or the clock; the same inputs give the same
// bytes in metrics.json and the PNGs. Every file is computed first and then written atomically.

#include <filesystem>
#include <ostream>
#include <string>

#include "eval/metrics.h"

namespace posebench::tools {

struct EvaluateOptions {
  std::filesystem::path data_dir;     // BOP dataset root (models/, {split}/)     --data
  std::filesystem::path results_csv;  // BOP results CSV                          --results
  std::filesystem::path out_dir;      // report folder, created                    --out
  std::string split = "test";         // split folder                              --split
  int overlay_images = 6;  // frames with overlays in report.html, >= 0           --overlays
  bool vsd = true;         // VSD renders both poses of each scored estimate        --no-vsd
  int threads = 0;         // render threads, 0 = one per core                     --threads
  bool quiet = false;      // no progress bar                                      --quiet
  // Throws InputError naming the flag when a value is impossible.
  void Check() const;
};

// The headline figures (eval/metrics.h).
using recognizer::eval::EvaluateSummary;

// Runs the evaluation and writes the report. Bad input (malformed CSV, an obj_id not in
// models_info.json, a row for an image not in the split, a dataset without models_info.json)
// throws InputError naming the file and line; nothing is written then.
EvaluateSummary RunEvaluate(const EvaluateOptions& options, std::ostream& out);

}  // namespace posebench::tools
