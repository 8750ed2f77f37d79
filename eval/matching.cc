#include "eval/matching.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>

#include "core/error.h"

namespace posebench::eval {
namespace {

using ImageObjectKey = std::tuple<int, int, int>;  // scene_id, im_id, obj_id

ImageObjectKey KeyOf(const GtInstance& gt) { return {gt.scene_id, gt.im_id, gt.obj_id}; }
ImageObjectKey KeyOf(const BopResult& est) { return {est.scene_id, est.im_id, est.obj_id}; }

bool IsValid(const GtInstance& gt, double visib_gt_min) { return gt.visib_fract >= visib_gt_min; }

// Instances of each (image, object), in the order of the gts span.
std::map<ImageObjectKey, std::vector<int>> GroupGts(std::span<const GtInstance> gts) {
  std::map<ImageObjectKey, std::vector<int>> groups;
  for (int i = 0; i < static_cast<int>(gts.size()); ++i) groups[KeyOf(gts[i])].push_back(i);
  return groups;
}

// Estimates of each (image, object), by decreasing score; std::stable_sort keeps the file order
// of equal scores, as Python's sorted does in bop_toolkit.
std::map<ImageObjectKey, std::vector<int>> GroupEstimatesByScore(
    std::span<const BopResult> estimates) {
  std::map<ImageObjectKey, std::vector<int>> groups;
  for (int i = 0; i < static_cast<int>(estimates.size()); ++i)
    groups[KeyOf(estimates[i])].push_back(i);
  for (auto& [key, indices] : groups) {
    std::stable_sort(indices.begin(), indices.end(),
                     [&](int a, int b) { return estimates[a].score > estimates[b].score; });
  }
  return groups;
}

// How many estimates of a group are evaluated (rule 2).
size_t TopCount(int n_top, size_t group_size, int valid_gt_count) {
  if (n_top == 0) return group_size;
  const size_t k = n_top < 0 ? static_cast<size_t>(valid_gt_count) : static_cast<size_t>(n_top);
  return std::min(group_size, k);
}

int CountValid(std::span<const GtInstance> gts, const std::vector<int>& indices,
               double visib_gt_min) {
  return static_cast<int>(std::count_if(indices.begin(), indices.end(),
                                        [&](int i) { return IsValid(gts[i], visib_gt_min); }));
}

// Pair indices of each estimate (pairs are grouped by estimate).
std::vector<std::vector<int>> PairsByEstimate(const ErrorTable& table) {
  std::vector<std::vector<int>> by_estimate(table.estimates.size());
  for (int i = 0; i < static_cast<int>(table.pairs.size()); ++i)
    by_estimate[table.pairs[i].est_index].push_back(i);
  return by_estimate;
}

// Greedy matching of rule 3 over all groups. considered(gt_index) says which instances may be
// matched; n_top as MatchingOptions. Returns est_index per gt (-1) and the error.
std::vector<GtMatch> GreedyMatch(const ErrorTable& table, ErrorType type, double threshold,
                                 int vsd_tau_index, int n_top,
                                 const std::function<bool(int)>& considered) {
  std::vector<GtMatch> matches(table.gts.size());
  for (int i = 0; i < static_cast<int>(table.gts.size()); ++i) {
    matches[i].gt_index = i;
    matches[i].valid = IsValid(table.gts[i], table.visib_gt_min);
  }
  const auto gt_groups = GroupGts(table.gts);
  const auto est_groups = GroupEstimatesByScore(table.estimates);
  const auto pairs_by_estimate = PairsByEstimate(table);
  for (const auto& [key, est_indices] : est_groups) {
    const auto gt_group = gt_groups.find(key);
    if (gt_group == gt_groups.end()) continue;  // no instance of this object in this image
    const int valid_count = CountValid(table.gts, gt_group->second, table.visib_gt_min);
    const size_t top = TopCount(n_top, est_indices.size(), valid_count);
    for (size_t rank = 0; rank < top; ++rank) {
      const int est_index = est_indices[rank];
      int best_gt = -1;
      double best_error = threshold;
      for (const int pair_index : pairs_by_estimate[est_index]) {
        const PairErrors& pair = table.pairs[pair_index];
        if (!considered(pair.gt_index) || matches[pair.gt_index].est_index >= 0) continue;
        const double error = NormalizedError(pair, type, vsd_tau_index);
        // Strictly below the best so far (initially the threshold); NaN never matches.
        if (error < best_error) {
          best_gt = pair.gt_index;
          best_error = error;
        }
      }
      if (best_gt >= 0) {
        matches[best_gt].est_index = est_index;
        matches[best_gt].error = best_error;
      }
    }
  }
  return matches;
}

}  // namespace

std::vector<GtInstance> GtInstancesOfScene(const BopScene& scene) {
  std::vector<GtInstance> instances;
  for (const auto& [im_id, gts] : scene.gt) {
    const auto info = scene.gt_info.find(im_id);
    for (int gt_id = 0; gt_id < static_cast<int>(gts.size()); ++gt_id) {
      GtInstance instance;
      instance.scene_id = scene.scene_id;
      instance.im_id = im_id;
      instance.gt_id = gt_id;
      instance.obj_id = gts[gt_id].obj_id;
      instance.cam_from_model = gts[gt_id].cam_from_model;
      instance.visib_fract = 1.0;
      if (info != scene.gt_info.end() && gt_id < static_cast<int>(info->second.size()))
        instance.visib_fract = info->second[gt_id].visib_fract;
      instances.push_back(instance);
    }
  }
  return instances;
}

std::string ErrorTypeName(ErrorType type) {
  switch (type) {
    case ErrorType::kVsd:
      return "vsd";
    case ErrorType::kMssd:
      return "mssd";
    case ErrorType::kMspd:
      return "mspd";
    case ErrorType::kAdd:
      return "add";
    case ErrorType::kAddS:
      return "adi";
    case ErrorType::kAddOrAddS:
      return "ad";
    case ErrorType::kRe:
      return "re";
    case ErrorType::kTe:
      return "te";
  }
  return "?";
}

double NormalizedError(const PairErrors& pair, ErrorType type, int vsd_tau_index) {
  switch (type) {
    case ErrorType::kVsd:
      if (vsd_tau_index < 0 || vsd_tau_index >= static_cast<int>(pair.vsd.size()))
        return std::numeric_limits<double>::quiet_NaN();
      return pair.vsd[vsd_tau_index];
    case ErrorType::kMssd:
      return pair.mssd_m / pair.diameter_m;
    case ErrorType::kMspd:
      return pair.mspd_px * 640.0 / pair.image_width_px;
    case ErrorType::kAdd:
      return pair.add_m / pair.diameter_m;
    case ErrorType::kAddS:
      return pair.adds_m / pair.diameter_m;
    case ErrorType::kAddOrAddS:
      return (pair.symmetric ? pair.adds_m : pair.add_m) / pair.diameter_m;
    case ErrorType::kRe:
      return pair.re_deg;
    case ErrorType::kTe:
      return pair.te_m;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

void ErrorTableOptions::Check() const {
  if (!(max_sym_disc_step > 0))
    throw InputError("max_sym_disc_step",
                     "must be positive, got " + std::to_string(max_sym_disc_step));
  if (!(visib_gt_min >= 0 && visib_gt_min <= 1))
    throw InputError("visib_gt_min", "must be in [0, 1], got " + std::to_string(visib_gt_min));
  for (const double tau : vsd_taus)
    if (!(tau > 0)) throw InputError("vsd_taus", "must be positive, got " + std::to_string(tau));
}

ErrorTable ComputeErrorTable(std::span<const GtInstance> gts, std::span<const BopResult> estimates,
                             const std::map<int, BopModelInfo>& models_info,
                             const std::map<int, std::vector<Eigen::Vector3d>>& model_points_m,
                             const IntrinsicsFunction& intrinsics, const VsdFunction& vsd,
                             const ErrorTableOptions& options) {
  options.Check();
  ErrorTable table;
  table.estimates.assign(estimates.begin(), estimates.end());
  table.gts.assign(gts.begin(), gts.end());
  table.visib_gt_min = options.visib_gt_min;
  if (vsd) table.vsd_taus = options.vsd_taus;

  const auto gt_groups = GroupGts(gts);
  // Which estimates are in the top-k of rule 2 (for VSD, whose renders are the costly part).
  std::vector<bool> in_top(estimates.size(), !options.vsd_top_k_only);
  if (options.vsd_top_k_only) {
    for (const auto& [key, est_indices] : GroupEstimatesByScore(estimates)) {
      const auto gt_group = gt_groups.find(key);
      if (gt_group == gt_groups.end()) continue;
      const size_t top =
          TopCount(-1, est_indices.size(), CountValid(gts, gt_group->second, options.visib_gt_min));
      for (size_t rank = 0; rank < top; ++rank) in_top[est_indices[rank]] = true;
    }
  }

  std::map<int, std::vector<Pose>> symmetries;  // by obj_id, computed once
  for (int est_index = 0; est_index < static_cast<int>(estimates.size()); ++est_index) {
    const BopResult& est = estimates[est_index];
    const auto gt_group = gt_groups.find(KeyOf(est));
    if (gt_group == gt_groups.end()) continue;
    const auto info = models_info.find(est.obj_id);
    const auto points = model_points_m.find(est.obj_id);
    POSEBENCH_CHECK(info != models_info.end()) << "no models_info for obj_id " << est.obj_id;
    POSEBENCH_CHECK(points != model_points_m.end() && !points->second.empty())
        << "no model points for obj_id " << est.obj_id;
    auto syms = symmetries.find(est.obj_id);
    if (syms == symmetries.end())
      syms =
          symmetries
              .emplace(est.obj_id, SymmetryTransformations(info->second, options.max_sym_disc_step))
              .first;
    const CameraIntrinsics K = intrinsics(est.scene_id, est.im_id);
    const bool symmetric =
        !info->second.symmetries.discrete.empty() || !info->second.symmetries.continuous.empty();
    for (const int gt_index : gt_group->second) {
      const GtInstance& gt = gts[gt_index];
      PairErrors pair;
      pair.est_index = est_index;
      pair.gt_index = gt_index;
      pair.re_deg = RotationErrorDeg(est.cam_from_model, gt.cam_from_model);
      pair.te_m = TranslationErrorM(est.cam_from_model, gt.cam_from_model);
      pair.add_m = Add(est.cam_from_model, gt.cam_from_model, points->second);
      pair.adds_m = AddS(est.cam_from_model, gt.cam_from_model, points->second);
      pair.mssd_m = Mssd(est.cam_from_model, gt.cam_from_model, points->second, syms->second);
      pair.mspd_px = Mspd(est.cam_from_model, gt.cam_from_model, points->second, syms->second, K);
      if (vsd && in_top[est_index]) {
        pair.vsd = vsd(est, gt, options.vsd_taus);
        POSEBENCH_CHECK(pair.vsd.size() == options.vsd_taus.size())
            << "the VSD function returned " << pair.vsd.size() << " errors for "
            << options.vsd_taus.size() << " taus";
      }
      pair.diameter_m = info->second.diameter_m;
      POSEBENCH_CHECK(pair.diameter_m > 0) << "obj_id " << est.obj_id << " has no diameter";
      pair.image_width_px = K.width_px;
      pair.symmetric = symmetric;
      table.pairs.push_back(std::move(pair));
    }
  }
  return table;
}

std::vector<GtMatch> MatchPoses(const ErrorTable& table, ErrorType type, double threshold,
                                int vsd_tau_index, const MatchingOptions& options) {
  // Localization (rule 1): only valid instances can be matched.
  return GreedyMatch(table, type, threshold, vsd_tau_index, options.n_top, [&](int gt_index) {
    return IsValid(table.gts[gt_index], table.visib_gt_min);
  });
}

double Recall(std::span<const GtMatch> matches) {
  int valid = 0, matched = 0;
  for (const GtMatch& m : matches) {
    if (!m.valid) continue;
    ++valid;
    if (m.est_index >= 0) ++matched;
  }
  return valid == 0 ? 0.0 : static_cast<double>(matched) / valid;
}

AverageRecall ComputeAverageRecall(const ErrorTable& table, ErrorType type,
                                   std::span<const double> thresholds,
                                   const MatchingOptions& options) {
  POSEBENCH_CHECK(!thresholds.empty()) << "no thresholds";
  AverageRecall result;
  result.type = type;
  result.thresholds.assign(thresholds.begin(), thresholds.end());
  int tau_count = 1;
  if (type == ErrorType::kVsd) {
    POSEBENCH_CHECK(!table.vsd_taus.empty()) << "the error table has no VSD";
    result.taus = table.vsd_taus;
    tau_count = static_cast<int>(table.vsd_taus.size());
  }
  std::map<int, double> obj_recall_sums;
  std::map<int, int> obj_valid;
  for (const GtInstance& gt : table.gts)
    if (IsValid(gt, table.visib_gt_min)) ++obj_valid[gt.obj_id];
  for (const auto& [obj_id, count] : obj_valid) {
    obj_recall_sums[obj_id] = 0;
    result.valid_gt_count += count;
  }
  for (int tau = 0; tau < tau_count; ++tau) {
    for (const double threshold : thresholds) {
      const std::vector<GtMatch> matches = MatchPoses(table, type, threshold, tau, options);
      result.recalls.push_back(Recall(matches));
      std::map<int, int> obj_matched;
      for (const GtMatch& m : matches)
        if (m.valid && m.est_index >= 0) ++obj_matched[table.gts[m.gt_index].obj_id];
      for (const auto& [obj_id, count] : obj_valid)
        obj_recall_sums[obj_id] += static_cast<double>(obj_matched[obj_id]) / count;
    }
  }
  result.average_recall = std::accumulate(result.recalls.begin(), result.recalls.end(), 0.0) /
                          static_cast<double>(result.recalls.size());
  for (const auto& [obj_id, sum] : obj_recall_sums)
    result.obj_average_recall[obj_id] = sum / static_cast<double>(result.recalls.size());
  return result;
}

Bop19Scores ComputeBop19Scores(const ErrorTable& table) {
  Bop19Scores scores;
  scores.mssd = ComputeAverageRecall(table, ErrorType::kMssd, BopMssdThresholds());
  scores.mspd = ComputeAverageRecall(table, ErrorType::kMspd, BopMspdThresholdsPx());
  if (!table.vsd_taus.empty()) {
    scores.vsd = ComputeAverageRecall(table, ErrorType::kVsd, BopVsdThresholds());
    scores.ar =
        (scores.vsd->average_recall + scores.mssd.average_recall + scores.mspd.average_recall) /
        3.0;
  } else {
    scores.ar = (scores.mssd.average_recall + scores.mspd.average_recall) / 2.0;
  }
  return scores;
}

std::vector<GtMatch> MatchAddDetections(const ErrorTable& table, double k) {
  // Every instance may be matched and every estimate counts (n_top 0); see matching.h.
  return GreedyMatch(table, ErrorType::kAddOrAddS, k, 0, 0, [](int) { return true; });
}

DetectionScores ComputeAddDetectionScores(const ErrorTable& table, double k) {
  DetectionScores scores;
  scores.k = k;
  const std::vector<GtMatch> matches = MatchAddDetections(table, k);
  int valid_count = 0, matched_estimates = 0;
  for (const GtMatch& m : matches) {
    if (m.valid) ++valid_count;
    if (m.est_index < 0) {
      if (m.valid) ++scores.false_negatives;
      continue;
    }
    ++matched_estimates;
    if (m.valid)
      ++scores.true_positives;
    else
      ++scores.ignored;
  }
  scores.false_positives = static_cast<int>(table.estimates.size()) - matched_estimates;
  const int counted = scores.true_positives + scores.false_positives;
  scores.precision = counted == 0 ? 0.0 : static_cast<double>(scores.true_positives) / counted;
  scores.recall = valid_count == 0 ? 0.0 : static_cast<double>(scores.true_positives) / valid_count;
  scores.f1 = scores.precision + scores.recall == 0
                  ? 0.0
                  : 2 * scores.precision * scores.recall / (scores.precision + scores.recall);
  return scores;
}

}  // namespace posebench::eval
