#include "pipelines/evaluate/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rgbd_frame.h"
#include "eval/matching.h"
#include "eval/pose_error.h"
#include "core/bop/results_csv.h"
#include "sim/sensor/render_world.h"
#include "eval/report_plots.h"

namespace posebench::tools {
namespace {

namespace fs = std::filesystem;
namespace ev = posebench::recognizer::eval;
using Json = nlohmann::ordered_json;
using ImageKey = std::pair<int, int>;  // scene_id, im_id

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
// Larger models are evaluated on every n-th vertex (MSSD costs points x 315 symmetries per pair);
// BOP's models_eval are resampled at about 1 mm, a few thousand to tens of thousands of points.
constexpr size_t kMaxEvalPoints = 20000;
// Overlays show at most this many estimates per image (the best-scored), so frames stay legible.
constexpr int kMaxOverlayEstimates = 12;
constexpr int kVisibBins = 10;
// The rotation / translation error histograms: fixed ranges, so reports of two runs compare.
constexpr int kErrorBins = 20;
constexpr double kRotHistMaxDeg = 30.0;
constexpr double kTransHistMaxMm = 60.0;

const char* const kPlotConfusion = "confusion_matrix.png";
const char* const kPlotRotHist = "rotation_error_hist.png";
const char* const kPlotTransHist = "translation_error_hist.png";
const char* const kPlotVisib = "recall_vs_visib.png";
const char* const kPlotPr = "precision_recall.png";

// One world per object holding its model at the origin; a render at cam_from_model moves the
// camera (world_from_cam = model_from_cam), so one committed world serves every pose and
// several threads at once.
class ModelRenderer {
 public:
  void Add(int obj_id, std::shared_ptr<const Mesh> mesh_in_model) {
    sim::RenderWorld world;
    world.AddObject(world.AddMesh(std::move(mesh_in_model)), Pose(), true);
    world.Commit();
    worlds_.emplace(obj_id, std::move(world));
  }
  // Exact Z in meters of the model alone (0 where it is not): what the ideal sensor delivers.
  cv::Mat DepthM(int obj_id, const Pose& cam_from_model, const CameraIntrinsics& K,
                 int threads) const {
    return worlds_.at(obj_id).RenderDepthOnly(cam_from_model.Inverse(), K, threads);
  }

 private:
  std::map<int, sim::RenderWorld> worlds_;
};

// The matched instance of each estimate (-1 when none), from the matches of eval/ (one per
// instance).
std::vector<int> GtOfEstimate(const std::vector<ev::GtMatch>& matches, size_t estimate_count) {
  std::vector<int> gt_of_est(estimate_count, -1);
  for (const ev::GtMatch& m : matches)
    if (m.est_index >= 0) gt_of_est[m.est_index] = m.gt_index;
  return gt_of_est;
}

double Median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double Ratio(double num, double den) { return den > 0 ? num / den : 0.0; }
double F1(double p, double r) { return p + r > 0 ? 2 * p * r / (p + r) : 0.0; }

// JSON number or null (NaN), so that metrics.json stays valid JSON.
Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

std::string Fixed(double v, int decimals = 4) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

std::string HtmlEscape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Id6(int id) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "%06d", id);
  return buffer;
}

struct DetectionCounts {
  int tp = 0, fp = 0, ignored = 0, valid = 0;
  double Precision() const { return Ratio(tp, tp + fp); }
  double Recall() const { return Ratio(tp, valid); }
  Json ToJson() const {
    const double p = Precision(), r = Recall();
    return Json{{"true_positives", tp},
                {"false_positives", fp},
                {"false_negatives", valid - tp},
                {"ignored", ignored},
                {"valid_gt_instances", valid},
                {"precision", p},
                {"recall", r},
                {"f1", F1(p, r)}};
  }
};

// Per estimate: 1 = true positive, 0 = false positive, -1 = ignored (matched an instance below
// visib_gt_min).
std::vector<int> EstimateOutcomes(const ev::ErrorTable& table, const std::vector<int>& gt_of_est) {
  std::vector<int> outcome(gt_of_est.size(), 0);
  for (size_t e = 0; e < gt_of_est.size(); ++e) {
    if (gt_of_est[e] < 0) continue;
    outcome[e] = table.gts[gt_of_est[e]].visib_fract >= table.visib_gt_min ? 1 : -1;
  }
  return outcome;
}

// Detection counts overall (obj_id 0) and per object.
std::map<int, DetectionCounts> CountDetections(const ev::ErrorTable& table,
                                               const std::vector<int>& outcome) {
  std::map<int, DetectionCounts> counts;
  counts[0];
  for (const ev::GtInstance& gt : table.gts) {
    counts[gt.obj_id];
    if (gt.visib_fract >= table.visib_gt_min) {
      ++counts[0].valid;
      ++counts[gt.obj_id].valid;
    }
  }
  for (size_t e = 0; e < outcome.size(); ++e) {
    for (const int key : {0, table.estimates[e].obj_id}) {
      DetectionCounts& c = counts[key];
      if (outcome[e] == 1)
        ++c.tp;
      else if (outcome[e] == 0)
        ++c.fp;
      else
        ++c.ignored;
    }
  }
  return counts;
}

struct Histogram {
  std::vector<double> edges, counts;
};
// Fixed bins over [0, max]; values beyond max go into the last bin (said in the axis label).
Histogram MakeHistogram(const std::vector<double>& values, double max, int bins) {
  Histogram h;
  for (int i = 0; i <= bins; ++i) h.edges.push_back(max * i / bins);
  h.counts.assign(bins, 0);
  for (const double v : values) {
    const int bin = std::clamp(static_cast<int>(std::floor(v / max * bins)), 0, bins - 1);
    h.counts[bin] += 1;
  }
  return h;
}

// The overlay of one image: each estimate's silhouette at its estimated pose, filled half
// transparent and outlined, green when correct (ADD(-S) < 0.1 d) and red when not; the
// ground-truth silhouettes are outlined thin in white for reference.
cv::Mat DrawOverlay(const cv::Mat& color_bgr, const std::vector<cv::Mat>& gt_depths,
                    const std::vector<std::pair<cv::Mat, bool>>& est_depths_correct,
                    const std::vector<std::string>& labels) {
  cv::Mat canvas = color_bgr.clone();
  for (const cv::Mat& depth : gt_depths) {
    std::vector<std::vector<cv::Point>> contours;
    cv::Mat mask = depth > kNoDepth;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(canvas, contours, -1, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  for (size_t i = 0; i < est_depths_correct.size(); ++i) {
    const auto& [depth, correct] = est_depths_correct[i];
    const cv::Scalar color = correct ? cv::Scalar(60, 200, 40) : cv::Scalar(40, 40, 230);
    const cv::Mat mask = depth > kNoDepth;
    if (cv::countNonZero(mask) == 0) continue;
    cv::Mat tinted;
    // A light tint keeps the image readable under the silhouette; the outline carries the color.
    cv::addWeighted(canvas, 0.72, cv::Mat(canvas.size(), canvas.type(), color), 0.28, 0, tinted);
    tinted.copyTo(canvas, mask);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(canvas, contours, -1, color, 2, cv::LINE_AA);
    const cv::Rect box = cv::boundingRect(mask);
    const cv::Point origin(std::max(2, box.x), std::max(14, box.y - 4));
    cv::putText(canvas, labels[i], origin, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3,
                cv::LINE_AA);
    cv::putText(canvas, labels[i], origin, cv::FONT_HERSHEY_SIMPLEX, 0.45, color, 1, cv::LINE_AA);
  }
  return canvas;
}

// Everything one evaluation reads and computes; the steps of RunEvaluate fill it in order.
struct Evaluation {
  // Inputs, read and checked against each other (ReadInputs).
  std::map<int, BopModelInfo> infos;
  std::map<int, BopScene> scenes;
  std::vector<ev::GtInstance> gts;
  std::vector<ev::BopResult> ests;
  std::set<int> obj_ids;  // of the ground truth and of the estimates
  double time_per_image_s = -1;
  std::vector<ev::ImageStageTiming> stage_timing;  // empty when the results have none
  fs::path stage_timing_path;
  // Models (LoadModels).
  std::map<int, std::vector<Eigen::Vector3d>> points_m;
  ModelRenderer renderer;
  // Errors (ComputeErrors).
  ev::ErrorTable table;
  std::map<std::pair<int, int>, int> pair_of;  // (est index, gt index) -> pair index
  int valid_count = 0;
  std::map<int, int> valid_by_obj;
  std::map<ImageKey, std::vector<int>> ests_of_image;  // in file order
  // Scores (ComputeScores).
  ev::Bop19Scores bop;
  ev::DetectionScores det10, det15;
  std::vector<int> gt_of_est_10;  // the ADD(-S) 0.1 d match of each estimate, -1 = none
  std::map<int, DetectionCounts> counts10, counts15;  // overall (key 0) and per object
  std::vector<double> pr_score, pr_precision, pr_recall;
  double average_precision = 0;
  // Instance recognition and occlusion (ComputeRecognition).
  std::vector<int> recognized_as;                   // per gt, obj_id or 0 = miss
  std::vector<int> confusion_rows, confusion_cols;  // obj_ids; a last "miss" column follows
  std::vector<std::vector<double>> confusion;
  std::map<int, int> recognized_by_obj;  // valid instances recognized as themselves
  double recognition_rate = 0;
  std::vector<int> bin_total, bin_detected, bin_recognized;  // per visib_fract bin
  // Error distributions (ComputeErrorStats).
  std::vector<double> correct_re_deg, correct_te_mm;
  std::vector<double> assoc_re_deg, assoc_te_m;
  std::map<int, std::vector<double>> assoc_re_by_obj, assoc_te_by_obj;
  int under_5cm_10deg = 0;
  std::map<int, int> under_5cm_10deg_by_obj;

  CameraIntrinsics Intrinsics(int scene_id, int im_id) const {
    return scenes.at(scene_id).cameras.at(im_id).intrinsics;
  }
  bool IsValid(int gt_index) const { return gts[gt_index].visib_fract >= table.visib_gt_min; }
};

void ReadInputs(const EvaluateOptions& options, const BopReader& reader, Evaluation& state) {
  const fs::path models_info_path = options.data_dir / "models" / "models_info.json";
  if (!fs::is_regular_file(models_info_path))
    throw InputError(models_info_path, "not found: a BOP dataset needs models/models_info.json");
  state.infos = reader.ReadModelsInfo();
  const std::vector<int> scene_ids = reader.SceneIds(options.split);
  if (scene_ids.empty())
    throw InputError(options.data_dir / options.split,
                     "has no scenes (--split " + options.split + ")");
  for (const int scene_id : scene_ids) {
    BopScene scene = reader.ReadScene(options.split, scene_id);
    for (const ev::GtInstance& gt : ev::GtInstancesOfScene(scene)) {
      if (!state.infos.count(gt.obj_id))
        throw InputError(reader.SceneDir(options.split, scene_id) / "scene_gt.json",
                         "image " + std::to_string(gt.im_id) + ": obj_id " +
                             std::to_string(gt.obj_id) + " is not in " + models_info_path.string());
      state.gts.push_back(gt);
    }
    state.scenes.emplace(scene_id, std::move(scene));
  }
  // "" when the split has this image, else why not.
  const auto not_in_split = [&](int scene_id, int im_id) -> std::string {
    const auto scene = state.scenes.find(scene_id);
    if (scene != state.scenes.end() && scene->second.cameras.count(im_id)) return "";
    return "scene " + std::to_string(scene_id) + " image " + std::to_string(im_id) +
           " is not in " + (options.data_dir / options.split).string();
  };
  state.ests = ev::ReadBopResults(options.results_csv);
  for (const ev::BopResult& r : state.ests) {
    const std::string where =
        options.results_csv.string() + ":line " + std::to_string(r.source_line);
    if (!state.infos.count(r.obj_id))
      throw InputError(where + ": obj_id " + std::to_string(r.obj_id) + " is not in " +
                       models_info_path.string());
    const std::string missing = not_in_split(r.scene_id, r.im_id);
    if (!missing.empty()) throw InputError(where + ": " + missing);
  }
  state.time_per_image_s = ev::AverageTimePerImageS(state.ests, options.results_csv);
  const fs::path stage_path = ev::StageTimingPathFor(options.results_csv);
  if (fs::exists(stage_path)) {
    state.stage_timing = ev::ReadStageTiming(stage_path);
    state.stage_timing_path = stage_path;
    for (std::size_t i = 0; i < state.stage_timing.size(); ++i) {
      const ev::ImageStageTiming& t = state.stage_timing[i];
      const std::string missing = not_in_split(t.scene_id, t.im_id);
      if (!missing.empty())
        throw InputError(stage_path, "images[" + std::to_string(i) + "]: " + missing);
    }
  }
  for (const auto& gt : state.gts) state.obj_ids.insert(gt.obj_id);
  for (const auto& r : state.ests) state.obj_ids.insert(r.obj_id);
}

// Points for the errors (subsampled beyond kMaxEvalPoints), meshes for the renders.
void LoadModels(const BopReader& reader, Evaluation& state) {
  for (const int obj_id : state.obj_ids) {
    auto mesh = std::make_shared<Mesh>(reader.ReadModel(obj_id));
    std::vector<Eigen::Vector3d> all = ev::ModelPointsM(*mesh);
    if (all.size() > kMaxEvalPoints) {
      const size_t stride = (all.size() + kMaxEvalPoints - 1) / kMaxEvalPoints;
      std::vector<Eigen::Vector3d> some;
      for (size_t i = 0; i < all.size(); i += stride) some.push_back(all[i]);
      all = std::move(some);
    }
    state.points_m.emplace(obj_id, std::move(all));
    state.renderer.Add(obj_id, std::move(mesh));
  }
}

cv::Mat SceneDepthM(const EvaluateOptions& options, const BopReader& reader,
                    const Evaluation& state, ImageKey key) {
  const BopFrame frame = reader.ReadFrame(options.split, state.scenes.at(key.first), key.second,
                                          BopFrameParts{false, true, false});
  if (!frame.depth_m.empty()) return frame.depth_m;
  const CameraIntrinsics K = state.Intrinsics(key.first, key.second);
  return cv::Mat::zeros(K.height_px, K.width_px, CV_32F);  // no depth: everything visible
}

// The error table, with VSD from renders of the model alone at both poses and the image's depth.
void ComputeErrors(const EvaluateOptions& options, const BopReader& reader, Evaluation& state) {
  // ComputeErrorTable calls the function estimate by estimate, so caching the image's depth, its
  // instances' renders and the last estimate's render avoids re-reading and re-rendering.
  struct VsdCache {
    ImageKey image{-1, -1};
    cv::Mat scene_depth_m;
    std::map<int, cv::Mat> gt_depth_m;  // by gt_id
    const ev::BopResult* estimate = nullptr;
    cv::Mat est_depth_m;
  } cache;
  const std::vector<ev::BopResult>& ests = state.ests;
  ProgressBar progress(static_cast<std::int64_t>(ests.size()), "estimates", options.quiet);
  const ev::VsdFunction vsd = [&](const ev::BopResult& e, const ev::GtInstance& g,
                                  std::span<const double> taus) {
    const CameraIntrinsics K = state.Intrinsics(e.scene_id, e.im_id);
    if (cache.image != ImageKey{e.scene_id, e.im_id}) {
      cache.image = {e.scene_id, e.im_id};
      cache.scene_depth_m = SceneDepthM(options, reader, state, cache.image);
      cache.gt_depth_m.clear();
    }
    auto gt_depth = cache.gt_depth_m.find(g.gt_id);
    if (gt_depth == cache.gt_depth_m.end())
      gt_depth = cache.gt_depth_m
                     .emplace(g.gt_id,
                              state.renderer.DepthM(g.obj_id, g.cam_from_model, K, options.threads))
                     .first;
    if (cache.estimate != &e) {
      cache.estimate = &e;
      cache.est_depth_m = state.renderer.DepthM(e.obj_id, e.cam_from_model, K, options.threads);
      if (&e >= ests.data() && &e < ests.data() + ests.size())
        progress.Update(&e - ests.data() + 1);
    }
    return ev::VsdNormalized(cache.est_depth_m, gt_depth->second, cache.scene_depth_m, K,
                             ev::kBopVsdDeltaM, state.infos.at(e.obj_id).diameter_m, taus);
  };
  state.table = ev::ComputeErrorTable(
      state.gts, ests, state.infos, state.points_m,
      [&](int scene_id, int im_id) { return state.Intrinsics(scene_id, im_id); },
      options.vsd ? vsd : ev::VsdFunction{});
  progress.Update(static_cast<std::int64_t>(ests.size()));
  progress.Finish();

  for (int p = 0; p < static_cast<int>(state.table.pairs.size()); ++p)
    state.pair_of[{state.table.pairs[p].est_index, state.table.pairs[p].gt_index}] = p;
  for (int g = 0; g < static_cast<int>(state.gts.size()); ++g) {
    if (!state.IsValid(g)) continue;
    ++state.valid_count;
    ++state.valid_by_obj[state.gts[g].obj_id];
  }
  for (int e = 0; e < static_cast<int>(ests.size()); ++e)
    state.ests_of_image[{ests[e].scene_id, ests[e].im_id}].push_back(e);
}

// BOP 2019 AR, ADD(-S) detection and the precision-recall curve.
void ComputeScores(Evaluation& state) {
  const ev::ErrorTable& table = state.table;
  state.bop = ev::ComputeBop19Scores(table);
  state.det10 = ev::ComputeAddDetectionScores(table, 0.1);
  state.det15 = ev::ComputeAddDetectionScores(table, 0.15);
  // The per-object figures come from the matching of ComputeAddDetectionScores.
  state.gt_of_est_10 = GtOfEstimate(ev::MatchAddDetections(table, 0.1), state.ests.size());
  const std::vector<int> outcome10 = EstimateOutcomes(table, state.gt_of_est_10);
  state.counts10 = CountDetections(table, outcome10);
  state.counts15 = CountDetections(
      table, EstimateOutcomes(table, GtOfEstimate(ev::MatchAddDetections(table, 0.15),
                                                  state.ests.size())));

  // Precision-recall over the score at 0.1 d, one matching for all: a point per distinct score.
  const std::vector<ev::BopResult>& ests = state.ests;
  const int n_est = static_cast<int>(ests.size());
  std::vector<int> by_score(n_est);
  std::iota(by_score.begin(), by_score.end(), 0);
  std::stable_sort(by_score.begin(), by_score.end(),
                   [&](int a, int b) { return ests[a].score > ests[b].score; });
  int tp = 0, fp = 0;
  for (int i = 0; i < n_est; ++i) {
    const int e = by_score[i];
    if (outcome10[e] == 1)
      ++tp;
    else if (outcome10[e] == 0)
      ++fp;
    if (i + 1 < n_est && ests[by_score[i + 1]].score == ests[e].score) continue;
    if (tp + fp == 0) continue;  // only ignored estimates so far: no point
    state.pr_score.push_back(ests[e].score);
    state.pr_precision.push_back(Ratio(tp, tp + fp));
    state.pr_recall.push_back(Ratio(tp, state.valid_count));
  }
  // Average precision: area under the precision envelope (the best precision at this recall or
  // beyond), all-point interpolation as PASCAL VOC 2010+.
  double previous_recall = 0, envelope = 0;
  std::vector<double> best_beyond(state.pr_precision.size());
  for (size_t i = best_beyond.size(); i-- > 0;)
    best_beyond[i] = envelope = std::max(envelope, state.pr_precision[i]);
  for (size_t i = 0; i < best_beyond.size(); ++i) {
    state.average_precision += (state.pr_recall[i] - previous_recall) * best_beyond[i];
    previous_recall = state.pr_recall[i];
  }
}

// What each instance was recognized as, the confusion matrix and the occlusion bins.
void ComputeRecognition(Evaluation& state) {
  const auto& gts = state.gts;
  const auto& ests = state.ests;
  const int n_gt = static_cast<int>(gts.size());
  state.recognized_as.assign(n_gt, 0);
  for (int g = 0; g < n_gt; ++g) {
    const auto it = state.ests_of_image.find({gts[g].scene_id, gts[g].im_id});
    if (it == state.ests_of_image.end()) continue;
    const double radius_m = 0.1 * state.infos.at(gts[g].obj_id).diameter_m;
    int best = -1;
    for (const int e : it->second) {  // file order: the first of equal scores wins
      const double distance_m =
          (ests[e].cam_from_model.translation() - gts[g].cam_from_model.translation()).norm();
      if (distance_m >= radius_m) continue;
      if (best < 0 || ests[e].score > ests[best].score) best = e;
    }
    if (best >= 0) state.recognized_as[g] = ests[best].obj_id;
  }
  std::set<int> rows, cols;
  for (int g = 0; g < n_gt; ++g) {
    if (!state.IsValid(g)) continue;
    rows.insert(gts[g].obj_id);
    cols.insert(gts[g].obj_id);
    if (state.recognized_as[g] > 0) cols.insert(state.recognized_as[g]);
  }
  state.confusion_rows.assign(rows.begin(), rows.end());
  state.confusion_cols.assign(cols.begin(), cols.end());
  state.confusion.assign(rows.size(), std::vector<double>(cols.size() + 1, 0));
  const auto index_of = [](const std::vector<int>& ids, int id) {
    return static_cast<int>(std::lower_bound(ids.begin(), ids.end(), id) - ids.begin());
  };
  int recognized = 0;
  for (int g = 0; g < n_gt; ++g) {
    if (!state.IsValid(g)) continue;
    const int col = state.recognized_as[g] == 0
                        ? static_cast<int>(cols.size())
                        : index_of(state.confusion_cols, state.recognized_as[g]);
    state.confusion[index_of(state.confusion_rows, gts[g].obj_id)][col] += 1;
    if (state.recognized_as[g] == gts[g].obj_id) {
      ++recognized;
      ++state.recognized_by_obj[gts[g].obj_id];
    }
  }
  state.recognition_rate = Ratio(recognized, state.valid_count);

  // Occlusion: every instance (valid or not) in its visib_fract bin; detected = matched by the
  // ADD(-S) 0.1 d detection matching, which may match any instance.
  std::vector<bool> detected(n_gt, false);
  for (const int g : state.gt_of_est_10)
    if (g >= 0) detected[g] = true;
  state.bin_total.assign(kVisibBins, 0);
  state.bin_detected.assign(kVisibBins, 0);
  state.bin_recognized.assign(kVisibBins, 0);
  for (int g = 0; g < n_gt; ++g) {
    // 1e-9: a visib_fract of exactly 0.3 belongs to [0.3, 0.4) despite rounding.
    const int bin = std::clamp(static_cast<int>(std::floor(gts[g].visib_fract * kVisibBins + 1e-9)),
                               0, kVisibBins - 1);
    ++state.bin_total[bin];
    state.bin_detected[bin] += detected[g];
    state.bin_recognized[bin] += state.recognized_as[g] == gts[g].obj_id;
  }
}

// Errors of correct detections, and of each valid instance's associated estimate.
void ComputeErrorStats(Evaluation& state) {
  const ev::ErrorTable& table = state.table;
  for (int e = 0; e < static_cast<int>(state.ests.size()); ++e) {
    const int g = state.gt_of_est_10[e];
    if (g < 0 || !state.IsValid(g)) continue;
    const ev::PairErrors& pair = table.pairs[state.pair_of.at({e, g})];
    state.correct_re_deg.push_back(pair.re_deg);
    state.correct_te_mm.push_back(pair.te_m * 1000);
  }
  // The association: per image and object, estimates by decreasing score, each takes the valid
  // instance with the lowest ADD(-S), no threshold (n_top 0: every estimate).
  const std::vector<int> associated =
      GtOfEstimate(ev::MatchPoses(table, ev::ErrorType::kAddOrAddS, kInf, 0,
                                  ev::MatchingOptions{.n_top = 0}),
                   state.ests.size());
  for (int e = 0; e < static_cast<int>(state.ests.size()); ++e) {
    if (associated[e] < 0) continue;
    const ev::PairErrors& pair = table.pairs[state.pair_of.at({e, associated[e]})];
    const int obj_id = state.ests[e].obj_id;  // that of the instance too
    state.assoc_re_deg.push_back(pair.re_deg);
    state.assoc_te_m.push_back(pair.te_m);
    state.assoc_re_by_obj[obj_id].push_back(pair.re_deg);
    state.assoc_te_by_obj[obj_id].push_back(pair.te_m);
    if (pair.te_m < 0.05 && pair.re_deg < 10) {
      ++state.under_5cm_10deg;
      ++state.under_5cm_10deg_by_obj[obj_id];
    }
  }
}

EvaluateSummary Summarize(const Evaluation& state) {
  EvaluateSummary s;
  s.ar_bop19 = state.bop.ar;
  s.ar_vsd = state.bop.vsd ? state.bop.vsd->average_recall : kNaN;
  s.ar_mssd = state.bop.mssd.average_recall;
  s.ar_mspd = state.bop.mspd.average_recall;
  s.precision_01 = state.det10.precision;
  s.recall_01 = state.det10.recall;
  s.f1_01 = state.det10.f1;
  s.precision_015 = state.det15.precision;
  s.recall_015 = state.det15.recall;
  s.f1_015 = state.det15.f1;
  s.recognition_rate = state.recognition_rate;
  s.median_rot_err_deg = Median(state.assoc_re_deg);
  s.median_trans_err_m = Median(state.assoc_te_m);
  s.share_under_5cm_10deg = Ratio(state.under_5cm_10deg, state.valid_count);
  s.mean_time_per_image_s = state.time_per_image_s;
  s.has_stage_timing = !state.stage_timing_path.empty();
  if (s.has_stage_timing) s.stages = ev::SummarizeStageTiming(state.stage_timing);
  s.estimates = static_cast<int>(state.ests.size());
  s.gt_instances = static_cast<int>(state.gts.size());
  s.valid_gt_instances = state.valid_count;
  return s;
}

Json PerObjectJson(const Evaluation& state) {
  Json per_object = Json::object();
  const auto find_or = [](const auto& map, int key, auto fallback) {
    const auto it = map.find(key);
    return it == map.end() ? fallback : it->second;
  };
  for (const int obj_id : state.obj_ids) {
    const auto obj_ar = [&](const ev::AverageRecall& ar) {
      const auto it = ar.obj_average_recall.find(obj_id);
      return it == ar.obj_average_recall.end() ? Json(nullptr) : Json(it->second);
    };
    const int valid = find_or(state.valid_by_obj, obj_id, 0);
    Json o;
    o["diameter_m"] = state.infos.at(obj_id).diameter_m;
    o["gt_instances"] = std::count_if(state.gts.begin(), state.gts.end(),
                                      [&](const ev::GtInstance& g) { return g.obj_id == obj_id; });
    o["valid_gt_instances"] = valid;
    o["estimates"] = std::count_if(state.ests.begin(), state.ests.end(),
                                   [&](const ev::BopResult& r) { return r.obj_id == obj_id; });
    o["ar_vsd"] = state.bop.vsd ? obj_ar(*state.bop.vsd) : Json(nullptr);
    o["ar_mssd"] = obj_ar(state.bop.mssd);
    o["ar_mspd"] = obj_ar(state.bop.mspd);
    o["add_0.1"] = state.counts10.at(obj_id).ToJson();
    o["add_0.15"] = state.counts15.at(obj_id).ToJson();
    o["recognition_rate"] =
        valid ? Json(Ratio(find_or(state.recognized_by_obj, obj_id, 0), valid)) : Json(nullptr);
    o["median_rot_err_deg"] =
        Number(Median(find_or(state.assoc_re_by_obj, obj_id, std::vector<double>{})));
    o["median_trans_err_m"] =
        Number(Median(find_or(state.assoc_te_by_obj, obj_id, std::vector<double>{})));
    o["share_under_5cm_10deg"] =
        valid ? Json(Ratio(find_or(state.under_5cm_10deg_by_obj, obj_id, 0), valid))
              : Json(nullptr);
    per_object[std::to_string(obj_id)] = o;
  }
  return per_object;
}

Json MetricsJson(const EvaluateOptions& options, const Evaluation& state, const EvaluateSummary& s,
                 const Histogram& rot_hist, const Histogram& trans_hist) {
  const auto recalls_json = [](const ev::AverageRecall& ar) {
    Json j{{"average_recall", ar.average_recall}, {"thresholds", ar.thresholds}};
    if (!ar.taus.empty()) j["taus"] = ar.taus;
    j["recalls"] = ar.recalls;
    return j;
  };
  const ev::Bop19Scores& bop = state.bop;
  Json pr_points = Json::array();
  for (size_t i = 0; i < state.pr_score.size(); ++i)
    pr_points.push_back(Json{{"score", state.pr_score[i]},
                             {"precision", state.pr_precision[i]},
                             {"recall", state.pr_recall[i]}});
  Json occlusion = Json::array();
  for (int b = 0; b < kVisibBins; ++b) {
    const int n = state.bin_total[b];
    occlusion.push_back(
        Json{{"visib_fract_min", b / 10.0},
             {"visib_fract_max", (b + 1) / 10.0},
             {"instances", n},
             {"recall_add_0.1", n ? Json(Ratio(state.bin_detected[b], n)) : Json(nullptr)},
             {"recognition_rate", n ? Json(Ratio(state.bin_recognized[b], n)) : Json(nullptr)}});
  }
  Json metrics;
  metrics["format"] = "posebench evaluate metrics 1";
  metrics["inputs"] = {{"data", options.data_dir.string()},
                       {"results", options.results_csv.string()},
                       {"split", options.split}};
  metrics["counts"] = {{"estimates", s.estimates},
                       {"gt_instances", s.gt_instances},
                       {"valid_gt_instances", s.valid_gt_instances},
                       {"visib_gt_min", state.table.visib_gt_min},
                       {"images_with_estimates", state.ests_of_image.size()}};
  metrics["bop19"] = {{"ar", bop.ar},
                      {"ar_vsd", Number(s.ar_vsd)},
                      {"ar_mssd", s.ar_mssd},
                      {"ar_mspd", s.ar_mspd},
                      {"vsd_computed", bop.vsd.has_value()},
                      {"vsd_delta_m", ev::kBopVsdDeltaM},
                      {"vsd", bop.vsd ? recalls_json(*bop.vsd) : Json(nullptr)},
                      {"mssd", recalls_json(bop.mssd)},
                      {"mspd", recalls_json(bop.mspd)}};
  metrics["add_detection"] = {{"0.1", state.counts10.at(0).ToJson()},
                              {"0.15", state.counts15.at(0).ToJson()}};
  metrics["precision_recall_0.1"] = {{"average_precision", state.average_precision},
                                     {"points", pr_points}};
  metrics["recognition"] = {
      {"rule",
       "highest-scoring estimate of any object in the image whose translation is within "
       "0.1 diameter of the instance's; valid instances"},
      {"rate", state.recognition_rate},
      {"confusion",
       {{"rows_gt_obj_id", state.confusion_rows},
        {"cols_recognized_obj_id", state.confusion_cols},
        {"last_col", "miss"},
        {"counts", state.confusion}}}};
  metrics["occlusion"] = occlusion;
  metrics["errors"] = {
      {"correct_detections_0.1",
       {{"count", state.correct_re_deg.size()},
        {"median_rot_err_deg", Number(Median(state.correct_re_deg))},
        {"median_trans_err_m", Number(Median(state.correct_te_mm) / 1000)},
        {"rot_hist", {{"edges_deg", rot_hist.edges}, {"counts", rot_hist.counts}}},
        {"trans_hist", {{"edges_mm", trans_hist.edges}, {"counts", trans_hist.counts}}}}},
      {"associated",
       {{"count", state.assoc_re_deg.size()},
        {"median_rot_err_deg", Number(s.median_rot_err_deg)},
        {"median_trans_err_m", Number(s.median_trans_err_m)},
        {"share_under_5cm_10deg", s.share_under_5cm_10deg}}}};
  metrics["timing"] = {{"mean_time_per_image_s", state.time_per_image_s}};
  if (s.has_stage_timing)
    metrics["timing"]["stages"] = {
        {"file", state.stage_timing_path.string()},
        {"images", s.stages.images},
        {"recognitions", s.stages.recognitions},
        {"mean_features_s_per_image", s.stages.mean_features_s},
        {"mean_integration_s_per_image", s.stages.mean_integration_s},
        {"mean_recognition_s_per_call", s.stages.mean_recognition_s},
        {"mean_correlation_cpu_s_per_call", s.stages.mean_correlation_cpu_s},
        {"mean_modes_cpu_s_per_call", s.stages.mean_modes_cpu_s}};
  metrics["per_object"] = PerObjectJson(state);
  return metrics;
}

using Files = std::vector<std::pair<fs::path, std::string>>;

void AddPlots(const Evaluation& state, const Histogram& rot_hist, const Histogram& trans_hist,
              const fs::path& out_dir, Files& files) {
  HeatmapPlot heat;
  heat.title = "Instance recognition (valid instances)";
  heat.row_axis_label = "true object";
  heat.col_axis_label = "recognized as";
  for (const int id : state.confusion_rows) heat.row_names.push_back("obj " + std::to_string(id));
  for (const int id : state.confusion_cols) heat.col_names.push_back(std::to_string(id));
  heat.col_names.push_back("miss");
  heat.values = state.confusion;
  for (const auto& row : state.confusion) {  // colored by the share of the row
    const double sum = std::accumulate(row.begin(), row.end(), 0.0);
    std::vector<double> shares;
    for (const double v : row) shares.push_back(sum > 0 ? v / sum : 0);
    heat.color_values.push_back(shares);
  }
  if (heat.row_names.empty()) {  // no valid instance: an empty matrix still renders
    heat.row_names = {"-"};
    heat.values = {std::vector<double>(heat.col_names.size(), 0)};
    heat.color_values = heat.values;
  }
  files.emplace_back(out_dir / kPlotConfusion, EncodePng(DrawHeatmap(heat)));

  HistogramPlot rot;
  rot.title = "Rotation error of correct detections (ADD(-S) < 0.1 d)";
  rot.x_label = "rotation error, degrees (last bin includes larger)";
  rot.bin_edges = rot_hist.edges;
  rot.counts = rot_hist.counts;
  rot.marker_x = {10.0};
  files.emplace_back(out_dir / kPlotRotHist, EncodePng(DrawHistogram(rot)));

  HistogramPlot trans;
  trans.title = "Translation error of correct detections (ADD(-S) < 0.1 d)";
  trans.x_label = "translation error, mm (last bin includes larger)";
  trans.bin_edges = trans_hist.edges;
  trans.counts = trans_hist.counts;
  trans.marker_x = {50.0};
  files.emplace_back(out_dir / kPlotTransHist, EncodePng(DrawHistogram(trans)));

  std::vector<double> visib_x, visib_recall, visib_recognition;
  for (int b = 0; b < kVisibBins; ++b) {
    if (state.bin_total[b] == 0) continue;  // no point for an empty bin
    visib_x.push_back((b + 0.5) / kVisibBins);
    visib_recall.push_back(Ratio(state.bin_detected[b], state.bin_total[b]));
    visib_recognition.push_back(Ratio(state.bin_recognized[b], state.bin_total[b]));
  }
  LinePlot visib;
  visib.title = "Recall against visible fraction (10 % bins)";
  visib.x_label = "visible fraction of the instance";
  visib.y_label = "share of instances";
  visib.y_max = 1.05;
  visib.series.push_back({"ADD(-S) < 0.1 d recall", visib_x, visib_recall, {180, 90, 30}, true});
  visib.series.push_back({"recognition rate", visib_x, visib_recognition, {40, 140, 240}, true});
  files.emplace_back(out_dir / kPlotVisib, EncodePng(DrawLinePlot(visib)));

  LinePlot pr;
  pr.title =
      "Precision-recall over the score (ADD(-S) < 0.1 d), AP " + Fixed(state.average_precision, 3);
  pr.x_label = "recall";
  pr.y_label = "precision";
  pr.y_max = 1.05;
  pr.series.push_back(
      {"", state.pr_recall, state.pr_precision, {180, 90, 30}, state.pr_recall.size() <= 60});
  files.emplace_back(out_dir / kPlotPr, EncodePng(DrawLinePlot(pr)));
}

struct OverlayInfo {
  std::string file;  // relative to REPORT_DIR
  ImageKey key;
  std::vector<std::string> rows;  // HTML table rows of its estimates
};

// Overlays of images spread evenly over those with estimates (or, without any, with ground truth).
std::vector<OverlayInfo> AddOverlays(const EvaluateOptions& options, const BopReader& reader,
                                     const Evaluation& state, Files& files) {
  const auto& gts = state.gts;
  const auto& ests = state.ests;
  std::vector<ImageKey> images;
  for (const auto& [key, unused] : state.ests_of_image) images.push_back(key);
  if (images.empty())
    for (const auto& gt : gts)
      if (images.empty() || images.back() != ImageKey{gt.scene_id, gt.im_id})
        images.push_back({gt.scene_id, gt.im_id});
  const int count = std::min<int>(options.overlay_images, static_cast<int>(images.size()));
  std::vector<OverlayInfo> overlays;
  for (int i = 0; i < count; ++i) {
    const ImageKey key = images[static_cast<size_t>(i) * images.size() / count];
    const auto [scene_id, im_id] = key;
    const CameraIntrinsics K = state.Intrinsics(scene_id, im_id);
    const BopFrame frame = reader.ReadFrame(options.split, state.scenes.at(scene_id), im_id,
                                            BopFrameParts{true, true, false});
    cv::Mat base = frame.color_bgr;
    if (base.empty() && !frame.depth_m.empty()) {  // no RGB: a gray depth image instead
      cv::Mat gray;
      double max_m = 0;
      cv::minMaxLoc(frame.depth_m, nullptr, &max_m);
      frame.depth_m.convertTo(gray, CV_8U, 255.0 / std::max(max_m, 1e-6));
      cv::cvtColor(gray, base, cv::COLOR_GRAY2BGR);
    }
    if (base.empty()) base = cv::Mat(K.height_px, K.width_px, CV_8UC3, cv::Scalar(0, 0, 0));
    std::vector<cv::Mat> gt_depths;
    std::vector<int> gt_indices;
    for (int g = 0; g < static_cast<int>(gts.size()); ++g) {
      if (ImageKey{gts[g].scene_id, gts[g].im_id} != key) continue;
      gt_indices.push_back(g);
      gt_depths.push_back(
          state.renderer.DepthM(gts[g].obj_id, gts[g].cam_from_model, K, options.threads));
    }
    std::vector<int> shown;
    if (state.ests_of_image.count(key)) shown = state.ests_of_image.at(key);
    std::stable_sort(shown.begin(), shown.end(),
                     [&](int a, int b) { return ests[a].score > ests[b].score; });
    if (static_cast<int>(shown.size()) > kMaxOverlayEstimates) shown.resize(kMaxOverlayEstimates);
    OverlayInfo info;
    info.key = key;
    info.file = "overlays/scene_" + Id6(scene_id) + "_im_" + Id6(im_id) + ".png";
    for (const int e : shown) {
      double best_add = kInf;  // the lowest ADD(-S) / d against an instance of its object
      for (const int g : gt_indices) {
        const auto p = state.pair_of.find({e, g});
        if (p != state.pair_of.end())
          best_add = std::min(best_add, ev::NormalizedError(state.table.pairs[p->second],
                                                            ev::ErrorType::kAddOrAddS));
      }
      const bool correct = state.gt_of_est_10[e] >= 0;
      info.rows.push_back("<tr><td>" + std::to_string(ests[e].obj_id) + "</td><td>" +
                          Fixed(ests[e].score, 3) + "</td><td>" + Fixed(best_add, 3) +
                          "</td><td class=\"" + (correct ? "ok\">correct" : "bad\">wrong") +
                          "</td></tr>");
    }
    std::reverse(shown.begin(), shown.end());  // the best-scored drawn last, on top
    std::vector<std::pair<cv::Mat, bool>> est_depths;
    std::vector<std::string> labels;
    for (const int e : shown) {
      est_depths.emplace_back(
          state.renderer.DepthM(ests[e].obj_id, ests[e].cam_from_model, K, options.threads),
          state.gt_of_est_10[e] >= 0);
      labels.push_back("obj " + std::to_string(ests[e].obj_id) + " " + Fixed(ests[e].score, 2));
    }
    files.emplace_back(options.out_dir / info.file,
                       EncodePng(DrawOverlay(base, gt_depths, est_depths, labels)));
    overlays.push_back(std::move(info));
  }
  return overlays;
}

using TableRows = std::vector<std::pair<std::string, std::string>>;

TableRows SummaryRows(const Evaluation& state, const EvaluateSummary& s) {
  TableRows rows = {
      {state.bop.vsd ? "BOP19 AR (mean of VSD, MSSD, MSPD)"
                     : "BOP19 AR (mean of MSSD, MSPD; no VSD)",
       Fixed(s.ar_bop19)},
      {"AR_VSD", Fixed(s.ar_vsd)},
      {"AR_MSSD", Fixed(s.ar_mssd)},
      {"AR_MSPD", Fixed(s.ar_mspd)},
      {"ADD(-S) 0.1d precision", Fixed(s.precision_01)},
      {"ADD(-S) 0.1d recall", Fixed(s.recall_01)},
      {"ADD(-S) 0.1d F1", Fixed(s.f1_01)},
      {"ADD(-S) 0.15d precision", Fixed(s.precision_015)},
      {"ADD(-S) 0.15d recall", Fixed(s.recall_015)},
      {"ADD(-S) 0.15d F1", Fixed(s.f1_015)},
      {"AP over score (0.1d)", Fixed(state.average_precision)},
      {"recognition rate", Fixed(s.recognition_rate)},
      {"median rotation error (deg)", Fixed(s.median_rot_err_deg, 3)},
      {"median translation error (m)", Fixed(s.median_trans_err_m, 5)},
      {"share under 5 cm and 10 deg", Fixed(s.share_under_5cm_10deg)},
      {"mean time per image (s)",
       s.mean_time_per_image_s < 0 ? "unknown" : Fixed(s.mean_time_per_image_s)},
  };
  if (s.has_stage_timing) {
    rows.push_back({"stage: features per image (s)", Fixed(s.stages.mean_features_s)});
    rows.push_back({"stage: scene integration per image (s)", Fixed(s.stages.mean_integration_s)});
    rows.push_back({"stage: recognition per call (s, " + std::to_string(s.stages.recognitions) +
                        " calls)",
                    Fixed(s.stages.mean_recognition_s)});
    rows.push_back({"  correlation per call (CPU s)", Fixed(s.stages.mean_correlation_cpu_s)});
    rows.push_back({"  mode finding per call (CPU s)", Fixed(s.stages.mean_modes_cpu_s)});
  }
  rows.insert(rows.end(), {
      {"estimates", std::to_string(s.estimates)},
      {"gt instances (valid)",
       std::to_string(s.gt_instances) + " (" + std::to_string(s.valid_gt_instances) + ")"},
  });
  return rows;
}

// report.html: relative links to files of REPORT_DIR only, no scripts, no network.
std::string ReportHtml(const EvaluateOptions& options, const TableRows& rows,
                       const Json& per_object, const std::vector<OverlayInfo>& overlays) {
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
       << "<title>posebench evaluation</title>\n<style>\n"
       << "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}\n"
       << "table{border-collapse:collapse;margin:8px 0 20px}\n"
       << "td,th{border:1px solid #ccc;padding:3px 10px;text-align:left}\n"
       << "th{background:#f0f0f0} td.num{text-align:right;font-family:monospace}\n"
       << ".ok{color:#1a7f1a;font-weight:bold} .bad{color:#c0201a;font-weight:bold}\n"
       << ".plots img{max-width:640px;margin:4px;border:1px solid #ddd}\n"
       << ".overlay{display:inline-block;vertical-align:top;margin:6px}\n"
       << ".overlay img{max-width:640px;border:1px solid #ddd}\n"
       << "</style></head><body>\n<h1>posebench evaluation</h1>\n"
       << "<p>Dataset <code>" << HtmlEscape(options.data_dir.string()) << "</code>, split <code>"
       << HtmlEscape(options.split) << "</code>; results <code>"
       << HtmlEscape(options.results_csv.string())
       << "</code>. Every figure, per object too: <a href=\"metrics.json\">metrics.json</a>.</p>\n"
       << "<h2>Summary</h2>\n<table><tr><th>figure</th><th>value</th></tr>\n";
  for (const auto& [name, value] : rows)
    html << "<tr><td>" << HtmlEscape(name) << "</td><td class=\"num\">" << value << "</td></tr>\n";
  html << "</table>\n<h2>Per object</h2>\n<table><tr><th>obj_id</th><th>gt (valid)</th>"
       << "<th>estimates</th><th>AR_VSD</th><th>AR_MSSD</th><th>AR_MSPD</th>"
       << "<th>ADD(-S) 0.1d P</th><th>R</th><th>F1</th><th>recognition</th>"
       << "<th>median re (deg)</th><th>median te (mm)</th></tr>\n";
  const auto cell = [](const Json& v, int decimals = 3, double scale = 1) {
    return "<td class=\"num\">" +
           (v.is_number() ? Fixed(v.get<double>() * scale, decimals) : std::string("n/a")) +
           "</td>";
  };
  for (const auto& [obj_id, o] : per_object.items()) {
    html << "<tr><td>" << obj_id << "</td><td class=\"num\">" << o["gt_instances"].dump() << " ("
         << o["valid_gt_instances"].dump() << ")</td>" << cell(o["estimates"], 0)
         << cell(o["ar_vsd"]) << cell(o["ar_mssd"]) << cell(o["ar_mspd"])
         << cell(o["add_0.1"]["precision"]) << cell(o["add_0.1"]["recall"])
         << cell(o["add_0.1"]["f1"]) << cell(o["recognition_rate"])
         << cell(o["median_rot_err_deg"], 2) << cell(o["median_trans_err_m"], 1, 1000) << "</tr>\n";
  }
  html << "</table>\n<h2>Plots</h2>\n<div class=\"plots\">\n";
  for (const char* plot : {kPlotPr, kPlotVisib, kPlotConfusion, kPlotRotHist, kPlotTransHist})
    html << "<img src=\"" << plot << "\" alt=\"" << plot << "\">\n";
  html
      << "</div>\n<h2>Overlays</h2>\n<p>Each estimate's model rendered at its estimated pose: "
      << "<span class=\"ok\">green</span> when correct (ADD(-S) &lt; 0.1 d), "
      << "<span class=\"bad\">red</span> when not; thin white outlines are the ground truth.</p>\n";
  for (const OverlayInfo& info : overlays) {
    html << "<div class=\"overlay\"><p>scene " << info.key.first << ", image " << info.key.second
         << "</p><img src=\"" << info.file << "\" alt=\"" << info.file << "\">\n"
         << "<table><tr><th>obj_id</th><th>score</th><th>ADD(-S)/d</th><th></th></tr>\n";
    for (const std::string& row : info.rows) html << row << "\n";
    html << "</table></div>\n";
  }
  html << "</body></html>\n";
  return html.str();
}

}  // namespace

void EvaluateOptions::Check() const {
  if (data_dir.empty()) throw InputError("--data: no dataset folder given");
  if (results_csv.empty()) throw InputError("--results: no results CSV given");
  if (out_dir.empty()) throw InputError("--out: no report folder given");
  if (split.empty()) throw InputError("--split: empty split name");
  if (overlay_images < 0)
    throw InputError("--overlays: must be >= 0, got " + std::to_string(overlay_images));
  if (threads < 0) throw InputError("--threads: must be >= 0, got " + std::to_string(threads));
  if (!fs::is_regular_file(results_csv)) throw InputError(results_csv, "no such file (--results)");
  if (fs::exists(out_dir) && !fs::is_directory(out_dir))
    throw InputError(out_dir, "exists and is not a folder (--out)");
}

EvaluateSummary RunEvaluate(const EvaluateOptions& options, std::ostream& out) {
  options.Check();
  const BopReader reader(options.data_dir);
  Evaluation evaluation;
  ReadInputs(options, reader, evaluation);  // every input check happens before any work
  LoadModels(reader, evaluation);
  ComputeErrors(options, reader, evaluation);
  ComputeScores(evaluation);
  ComputeRecognition(evaluation);
  ComputeErrorStats(evaluation);
  const EvaluateSummary summary = Summarize(evaluation);

  // Everything is encoded in memory first and then written (temporaries, then renames), so a
  // failure leaves no half-written report; report.html goes last.
  const Histogram rot_hist = MakeHistogram(evaluation.correct_re_deg, kRotHistMaxDeg, kErrorBins);
  const Histogram trans_hist = MakeHistogram(evaluation.correct_te_mm, kTransHistMaxMm, kErrorBins);
  const Json metrics = MetricsJson(options, evaluation, summary, rot_hist, trans_hist);
  Files files;
  AddPlots(evaluation, rot_hist, trans_hist, options.out_dir, files);
  const std::vector<OverlayInfo> overlays = AddOverlays(options, reader, evaluation, files);
  const TableRows rows = SummaryRows(evaluation, summary);
  files.emplace_back(options.out_dir / "metrics.json", metrics.dump(2) + "\n");
  files.emplace_back(options.out_dir / "report.html",
                     ReportHtml(options, rows, metrics["per_object"], overlays));
  WriteFilesAtomically(files);

  size_t name_width = 0;
  for (const auto& [name, value] : rows) name_width = std::max(name_width, name.size());
  out << "figure" << std::string(name_width - 6 + 2, ' ') << "value\n";
  for (const auto& [name, value] : rows)
    out << name << std::string(name_width - name.size() + 2, ' ') << value << "\n";
  out << "report: " << (options.out_dir / "report.html").string() << "\n";
  return summary;
}

}  // namespace posebench::tools
