#include "recognizer/recognizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <iterator>
#include <numbers>
#include <numeric>
#include <optional>

#include "core/error.h"
#include "core/parallel.h"
#include "core/util.h"
#include "recognizer/model_files/binary_io.h"

namespace posebench::recognizer {
namespace {

// Calibration: a mode of the right model this close to the truth is a true detection.
constexpr double kCalibrationMaxTranslationM = 0.02;
constexpr double kCalibrationMaxRotationDeg = 15.0;
constexpr char kModelKind[] = "object model";

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double position = q * double(values.size() - 1);
  const std::size_t low = std::size_t(std::floor(position));
  const std::size_t high = std::min(values.size() - 1, low + 1);
  const double f = position - double(low);
  return values[low] * (1 - f) + values[high] * f;
}

double FractionAtLeast(const std::vector<double>& values, double threshold) {
  if (values.empty()) return 0;
  return double(std::count_if(values.begin(), values.end(),
                              [&](double v) { return v >= threshold; })) /
         double(values.size());
}

}  // namespace

std::uint64_t VocabularyChecksum(const Vocabulary& vocabulary) {
  const cv::Mat& words = vocabulary.words();
  POSEBENCH_CHECK(words.isContinuous() && words.type() == CV_32F);
  return Fnv1a64(std::string_view(reinterpret_cast<const char*>(words.data),
                                  words.total() * words.elemSize()));
}

void RecognizerOptions::Check() const {
  keypoints.Check();
  mixture.Check();
  correlation.Check();
  modes.Check();
  if (!(max_word_ratio > 0 && max_word_ratio <= 1))
    throw InputError("--word-ratio: must be in (0, 1], got " + std::to_string(max_word_ratio));
  if (!(same_instance_fraction >= 0)) throw InputError("same_instance_fraction: must be >= 0");
  if (max_detections_per_object < 1) throw InputError("max_detections_per_object: must be >= 1");
  if (!(min_score > 0)) throw InputError("--min-score: must be > 0");
  if (!(min_model_votes >= 0)) throw InputError("--min-votes: must be >= 0");
  verification.Check();
  prescreen.Check();
  if (prescreen_views < 1) throw InputError("prescreen_views: must be >= 1");
  if (axis_turns < 0 || axis_turns > 360) throw InputError("axis_turns: must be in [0, 360]");
  if (verify_starts < 0 || verify_starts > 10000)
    throw InputError("--verify-starts: must be in [0, 10000], got " +
                     std::to_string(verify_starts));
  if (verify_modes < 1 || verify_modes > 1000)
    throw InputError("--verify-modes: must be in [1, 1000], got " + std::to_string(verify_modes));
  if (verify_per_place < 0) throw InputError("--verify-per-place: must be >= 0 (0 = no limit)");
  if (!(verify_min_mode_score >= 0)) throw InputError("--min-mode-score: must be >= 0");
  if (!(min_fit > 0 && min_fit <= 1))
    throw InputError("--min-fit: must be in (0, 1], got " + std::to_string(min_fit));
  if (threads < 0) throw InputError("--threads: must be >= 0");
}

int FrameWords::VotingKeypoints() const {
  return int(std::count_if(words.begin(), words.end(), [](int w) { return w >= 0; }));
}

int WordCount(const Vocabulary& vocabulary, const RecognizerOptions& options) {
  return vocabulary.size() + (options.global_features ? options.global.Words() : 0) +
         (options.shape_keypoints ? options.shape.Words() : 0);
}

FrameWords DescribeFrame(const RgbdFrame& frame, const Vocabulary& vocabulary,
                         const RecognizerOptions& options, const cv::Mat& mask) {
  FrameWords out;
  out.features = ExtractFeatures(frame, options.keypoints, mask);
  if (!out.features.keypoints.empty())
    out.words = vocabulary.AssignAll(out.features.descriptors, options.max_word_ratio);
  if (options.global_features) {
    for (const std::vector<Eigen::Vector3d>& segment : FrameSegments(frame, mask, options.global)) {
      for (const GlobalVote& vote : SegmentVotes(segment, frame.intrinsics, options.global)) {
        Keypoint6D k;
        k.cam_from_keypoint = vote.cam_from_segment;
        k.covariance_in_keypoint = vote.covariance_in_segment;
        k.pixel = vote.pixel;
        out.features.keypoints.push_back(k);
        out.words.push_back(vocabulary.size() + vote.word);
      }
    }
  }
  if (options.shape_keypoints) {
    const int first_word =
        vocabulary.size() + (options.global_features ? options.global.Words() : 0);
    for (const ShapeKeypoint& s :
         ExtractShapeKeypoints(frame, options.shape, options.keypoints, mask)) {
      out.features.keypoints.push_back(s.keypoint);
      out.words.push_back(first_word + s.word);
      ++out.features.shape_keypoints;
    }
  }
  return out;
}

int ObjectModel::ComponentCount() const {
  int count = 0;
  for (const PoseMixture& mixture : words) count += int(mixture.components().size());
  return count;
}

int ObjectModel::NonEmptyWords() const {
  return int(
      std::count_if(words.begin(), words.end(), [](const PoseMixture& m) { return !m.empty(); }));
}

// ---------------------------------------------------------------------------------------------
// Training

ObjectModelBuilder::ObjectModelBuilder(int obj_id, std::string name, const Vocabulary& vocabulary,
                                       const RecognizerOptions& options)
    : options_(options) {
  options.Check();
  model_.obj_id = obj_id;
  model_.name = std::move(name);
  model_.kind = options.kind;
  model_.words.assign(std::size_t(WordCount(vocabulary, options)), PoseMixture(options.kind));
  model_.global_words = options.global_features ? options.global.Words() : 0;
  model_.shape_words = options.shape_keypoints ? options.shape.Words() : 0;
  model_.vocabulary_checksum = VocabularyChecksum(vocabulary);
  model_.max_word_ratio = options.max_word_ratio;
  model_.sift_contrast_threshold = options.keypoints.sift_contrast_threshold;
}

void ObjectModelBuilder::AddView(const FrameWords& view, const Pose& cam_from_model,
                                 const cv::Mat& depth_m, const cv::Mat& mask,
                                 const CameraIntrinsics& intrinsics) {
  POSEBENCH_CHECK(view.words.size() == view.features.keypoints.size());
  const Pose model_from_cam = cam_from_model.Inverse();
  for (std::size_t i = 0; i < view.words.size(); ++i) {
    const int word = view.words[i];
    if (word < 0) continue;
    POSEBENCH_CHECK(word < int(model_.words.size()));
    const Keypoint6D& keypoint = view.features.keypoints[i];
    model_.words[std::size_t(word)].Add(
        ObservationGaussian(options_.kind, model_from_cam * keypoint.cam_from_keypoint,
                            keypoint.covariance_in_keypoint),
        options_.mixture);
    ++model_.training_votes;
  }
  // The reference centroid: the observed surface points of the object (every other pixel).
  if (!depth_m.empty() && !mask.empty()) {
    POSEBENCH_CHECK(depth_m.size() == mask.size() && depth_m.type() == CV_32F &&
                    mask.type() == CV_8U);
    for (int v = 0; v < depth_m.rows; v += 2) {
      const float* depth_row = depth_m.ptr<float>(v);
      const std::uint8_t* mask_row = mask.ptr<std::uint8_t>(v);
      for (int u = 0; u < depth_m.cols; u += 2) {
        if (!mask_row[u] || !HasDepth(depth_row[u])) continue;
        const Eigen::Vector3d x_in_model =
            model_from_cam * intrinsics.Unproject(Eigen::Vector2d(u, v), depth_row[u]);
        point_sum_in_model_ += x_in_model;
        point_count_ += 1;
        min_in_model_ = min_in_model_.cwiseMin(x_in_model);
        max_in_model_ = max_in_model_.cwiseMax(x_in_model);
      }
    }
  }
  ++frames_;
}

ObjectModel ObjectModelBuilder::Finish() {
  model_.training_frames = frames_;
  if (point_count_ > 0) {
    model_.model_from_reference =
        Pose(Eigen::Quaterniond::Identity(), point_sum_in_model_ / point_count_);
    model_.extent_m = (max_in_model_ - min_in_model_).maxCoeff();
  }
  // Training integrated model_from_keypoint; the model holds reference_from_keypoint.
  const Pose reference_from_model = model_.model_from_reference.Inverse();
  for (PoseMixture& mixture : model_.words) {
    std::vector<PoseGaussian> moved;
    moved.reserve(mixture.components().size());
    for (const PoseGaussian& g : mixture.components())
      if (g.weight >= options_.min_model_votes)
        moved.push_back(TransformGaussian(model_.kind, reference_from_model, g));
    mixture.SetComponents(std::move(moved));
  }
  return std::move(model_);
}

// ---------------------------------------------------------------------------------------------
// Scene

SceneModel::SceneModel(MixtureKind kind, int words, const RecognizerOptions& options)
    : kind_(kind),
      mixture_options_(options.mixture),
      words_(std::size_t(words), PoseMixture(kind)),
      recent_(std::size_t(words), 0) {
  POSEBENCH_CHECK(words > 0);
}

void SceneModel::AddFrame(const FrameWords& frame, const Pose& world_from_cam) {
  POSEBENCH_CHECK(frame.words.size() == frame.features.keypoints.size());
  for (std::size_t i = 0; i < frame.words.size(); ++i) {
    const int word = frame.words[i];
    if (word < 0) continue;
    POSEBENCH_CHECK(word < int(words_.size()));
    const Keypoint6D& keypoint = frame.features.keypoints[i];
    words_[std::size_t(word)].Add(
        ObservationGaussian(kind_, world_from_cam * keypoint.cam_from_keypoint,
                            keypoint.covariance_in_keypoint),
        mixture_options_);
    recent_[std::size_t(word)] = 1;
  }
  ++frames_;
}

void SceneModel::ResetRecentWords() { std::fill(recent_.begin(), recent_.end(), 0); }

int SceneModel::ComponentCount() const {
  int count = 0;
  for (const PoseMixture& mixture : words_) count += int(mixture.components().size());
  return count;
}

namespace {
// Whether two models describe scenes the same way (method, word ratio, SIFT contrast, global
// features).
bool SameFrontEnd(const ObjectModel& a, const ObjectModel& b) {
  return a.kind == b.kind && a.max_word_ratio == b.max_word_ratio &&
         a.sift_contrast_threshold == b.sift_contrast_threshold &&
         a.global_words == b.global_words && a.shape_words == b.shape_words;
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// Recognition

Recognizer::Recognizer(std::vector<ObjectModel> models, RecognizerOptions options)
    : models_(std::move(models)), options_(std::move(options)) {
  options_.Check();
  for (const ObjectModel& model : models_) {
    if (model.kind != options_.kind)
      throw InputError("object model " + std::to_string(model.obj_id) + " is a " +
                       std::string(MixtureKindName(model.kind)) + " model, the recognizer runs " +
                       std::string(MixtureKindName(options_.kind)));
  }
  RebuildObjects();
  selection_.verification = options_.verification;
  selection_.prescreen = options_.prescreen;
  selection_.axis_turns = options_.axis_turns;
  selection_.min_fit = options_.min_fit;
  selection_.same_instance_fraction = options_.same_instance_fraction;
  selection_.max_detections_per_object = options_.max_detections_per_object;
  selection_.threads = options_.threads;
}

std::vector<int> Recognizer::Candidates(const SceneModel& scene) const {
  std::vector<int> candidates;
  for (int i = 0; i < int(models_.size()); ++i) {
    const ObjectModel& model = models_[std::size_t(i)];
    if (model.words.size() != scene.words().size()) continue;
    for (std::size_t w = 0; w < model.words.size(); ++w) {
      if (scene.recent_words()[w] && !model.words[w].empty()) {
        candidates.push_back(i);
        break;
      }
    }
  }
  return candidates;
}

std::vector<Mode> Recognizer::Correlate(const ObjectModel& model, const SceneModel& scene,
                                        CorrelationCost* cost, std::vector<Pose>* starts,
                                        int max_starts) const {
  POSEBENCH_CHECK(model.words.size() == scene.words().size());
  if (model.training_frames <= 0 || scene.frames() <= 0) return {};
  const auto start = std::chrono::steady_clock::now();
  const double frames_per_pose =
      double(model.training_frames) / double(std::max(1, model.training_poses));
  const double weight_scale = 1.0 / (frames_per_pose * double(scene.frames()));
  HypothesisCollector collector(model.kind, options_.correlation);
  for (std::size_t w = 0; w < model.words.size(); ++w) {
    const PoseMixture& model_words = model.words[w];
    const PoseMixture& scene_words = scene.words()[w];
    if (model_words.empty() || scene_words.empty()) continue;
    collector.Add(model_words, scene_words, weight_scale);
  }
  const PrunedHypotheses mixture = collector.TakePruned();
  const long long pair_count = collector.pairs();
  const auto correlated = std::chrono::steady_clock::now();
  std::vector<Mode> modes;
  if (mixture.size() > 0) modes = FindModes(model.kind, mixture, options_.modes);
  if (starts) {
    starts->clear();
    for (int i : RankedStarts(model.kind, mixture, options_.modes, max_starts))
      starts->push_back(mixture.mean(i));
  }
  if (cost) {
    const auto done = std::chrono::steady_clock::now();
    cost->pairs += pair_count;
    cost->hypotheses += mixture.size();
    cost->evaluated_pairs += collector.evaluated();
    cost->correlation_s += std::chrono::duration<double>(correlated - start).count();
    cost->modes_s += std::chrono::duration<double>(done - correlated).count();
  }
  return modes;
}

void Recognizer::RebuildObjects() {
  objects_.clear();
  for (const ObjectModel& model : models_)  // after models_ is complete: they point into it
    objects_.push_back(
        {model.obj_id, &model.surface, PrincipalAxes(model.surface), model.extent_m});
}

void AppendSceneKeypoints(const FrameWords& frame, const Pose& world_from_cam,
                          std::size_t frame_index, std::vector<SceneKeypoint>* keypoints) {
  POSEBENCH_CHECK(keypoints != nullptr && frame.words.size() == frame.features.keypoints.size());
  for (std::size_t i = 0; i < frame.words.size(); ++i) {
    if (frame.words[i] < 0) continue;
    const Keypoint6D& k = frame.features.keypoints[i];
    keypoints->push_back({frame_index, frame.words[i], world_from_cam * k.cam_from_keypoint,
                          k.covariance_in_keypoint, k.pixel});
  }
}

void LearnOptions::Check() const {
  if (!(min_fit > 0 && min_fit <= 1))
    throw InputError("--learn-min-fit: must be in (0, 1], got " + FormatNumber(min_fit));
}

std::vector<LearnedDetection> Recognizer::Learn(std::span<const Detection> detections,
                                                std::span<const SceneKeypoint> keypoints,
                                                std::span<const DepthView> views,
                                                const LearnOptions& options) {
  options.Check();
  std::vector<int> model_of(detections.size(), -1);  // index into models_, -1: not learned from
  for (std::size_t d = 0; d < detections.size(); ++d) {
    const Detection& detection = detections[d];
    if (!detection.verified || detection.score < options.min_fit) continue;
    for (std::size_t m = 0; m < models_.size(); ++m)
      if (models_[m].obj_id == detection.obj_id) model_of[d] = int(m);
  }
  std::vector<std::vector<const SceneKeypoint*>> members(detections.size());
  for (const SceneKeypoint& keypoint : keypoints) {
    POSEBENCH_CHECK(keypoint.frame < views.size())
        << "keypoint of frame " << keypoint.frame << ", the scene has " << views.size();
    const int width = views[keypoint.frame].intrinsics.width_px;
    const int u = int(std::lround(keypoint.pixel.x())), v = int(std::lround(keypoint.pixel.y()));
    auto confirmed = [&](const Detection& detection) {
      const std::vector<std::uint64_t>& cells = detection.verification.inlier_cells;
      for (int dv = -4; dv <= 4; dv += 4)
        for (int du = -4; du <= 4; du += 4)
          if (u + du >= 0 && v + dv >= 0 &&
              std::binary_search(cells.begin(), cells.end(),
                                 InlierCell(keypoint.frame, u + du, v + dv, width)))
            return true;
      return false;
    };
    // On the object: within the surface sample's spacing plus 5 mm of one of its points (a cell
    // at the object's outline also holds keypoints of what lies behind or beside it).
    auto on_surface = [&](std::size_t d) {
      const ObjectModel& model = models_[std::size_t(model_of[d])];
      const Eigen::Vector3f p =
          (detections[d].world_from_model.Inverse() * keypoint.world_from_keypoint.translation())
              .cast<float>();
      const float tolerance = float(model.surface.spacing_m + 0.005);
      for (const Eigen::Vector3f& q : model.surface.points_in_model)
        if ((q - p).squaredNorm() <= tolerance * tolerance) return true;
      return false;
    };
    for (std::size_t d = 0; d < detections.size(); ++d) {
      if (model_of[d] < 0 || !confirmed(detections[d])) continue;
      if (on_surface(d)) members[d].push_back(&keypoint);
      break;  // the cell is the first detection's, on its surface or not
    }
  }
  std::vector<LearnedDetection> learned;
  for (std::size_t d = 0; d < detections.size(); ++d) {
    if (members[d].empty()) continue;
    ObjectModel& model = models_[std::size_t(model_of[d])];
    const int complexity_before = model.ComponentCount();
    const Pose reference_from_world =
        model.model_from_reference.Inverse() * detections[d].world_from_model.Inverse();
    for (const SceneKeypoint* keypoint : members[d])
      model.words[std::size_t(keypoint->word)].Add(
          ObservationGaussian(model.kind, reference_from_world * keypoint->world_from_keypoint,
                              keypoint->covariance_in_keypoint),
          options_.mixture);
    model.training_frames += int(views.size());
    model.training_poses += 1;
    model.training_votes += int(members[d].size());
    if (complexity_before > 0)
      model.alpha *= double(model.ComponentCount()) / double(complexity_before);
    learned.push_back({model.obj_id, int(members[d].size())});
  }
  return learned;
}

void Recognizer::AddModel(ObjectModel model) {
  if (model.kind != options_.kind)
    throw InputError("object model " + std::to_string(model.obj_id) + " is a " +
                     std::string(MixtureKindName(model.kind)) + " model, the recognizer runs " +
                     std::string(MixtureKindName(options_.kind)));
  for (const ObjectModel& other : models_) {
    if (other.obj_id == model.obj_id)
      throw InputError("object model " + std::to_string(model.obj_id) +
                       ": the recognizer already holds a model of this obj_id");
    if (other.vocabulary_checksum != model.vocabulary_checksum || !SameFrontEnd(other, model))
      throw InputError("object model " + std::to_string(model.obj_id) +
                       " was trained with another vocabulary or other settings (method, word "
                       "ratio or SIFT contrast threshold) than the recognizer's models");
  }
  models_.push_back(std::move(model));
  RebuildObjects();  // the vector may have moved
}

Pose Recognizer::WorldFromModel(const ObjectModel& model, const Mode& mode) {
  return mode.pose * model.model_from_reference.Inverse();
}

bool Recognizer::Verifies() const {
  return options_.verify && !models_.empty() &&
         std::all_of(models_.begin(), models_.end(),
                     [](const ObjectModel& m) { return !m.surface.empty(); });
}

std::vector<Detection> Recognizer::Recognize(const SceneModel& scene,
                                             std::span<const DepthView> views,
                                             RecognitionStats* stats) const {
  const auto start = std::chrono::steady_clock::now();
  const bool verify = Verifies() && !views.empty();
  const std::vector<int> candidates = Candidates(scene);
  const std::vector<DepthView> prescreen_views =
      verify ? SpreadViews(views, options_.prescreen_views) : std::vector<DepthView>();
  std::vector<std::vector<Detection>> per_candidate(candidates.size());
  std::vector<CorrelationCost> costs(candidates.size());
  // The costliest candidates first (by component pairs), so that the threads finish together;
  // each writes its own outputs, merged in candidate order below.
  std::vector<long long> pairs(candidates.size(), 0);
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    const ObjectModel& model = models_[std::size_t(candidates[c])];
    for (std::size_t w = 0; w < model.words.size(); ++w)
      pairs[c] += (long long)model.words[w].components().size() *
                  (long long)scene.words()[w].components().size();
  }
  std::vector<int> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return pairs[a] > pairs[b]; });
  ParallelFor(int(candidates.size()), options_.threads, [&](int k) {
    const int c = order[std::size_t(k)];
    const ObjectModel& model = models_[std::size_t(candidates[std::size_t(c)])];
    if (model.alpha <= 0) return;
    std::vector<Pose> starts;
    const std::vector<Mode> modes = Correlate(model, scene, &costs[std::size_t(c)],
                                              verify ? &starts : nullptr, options_.verify_starts);
    std::vector<Detection>& out = per_candidate[std::size_t(c)];
    if (verify) {
      // Modes (best first, down to verify_min_mode_score), then the unclimbed starts; the
      // prescreen keeps the best verify_modes of them (ties: that order).
      std::vector<Detection> hypotheses;
      for (const Mode& mode : modes) {
        const double score = mode.density / model.alpha;
        if (score < options_.verify_min_mode_score) break;
        hypotheses.push_back(
            {model.obj_id, WorldFromModel(model, mode), score, mode.density, score, false, {}});
      }
      for (const Pose& start : starts)
        hypotheses.push_back(
            {model.obj_id, start * model.model_from_reference.Inverse(), 0, 0, 0, false, {}});
      const auto prescreen_start = std::chrono::steady_clock::now();
      std::vector<Pose> poses;
      for (const Detection& h : hypotheses) poses.push_back(h.world_from_model);
      for (std::size_t h :
           PrescreenBest(objects_[std::size_t(candidates[std::size_t(c)])], poses, prescreen_views,
                         options_.prescreen, options_.verify_modes, options_.verify_per_place,
                         options_.same_instance_fraction))
        out.push_back(hypotheses[h]);
      costs[std::size_t(c)].prescreen_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - prescreen_start).count();
      return;
    }
    for (const Mode& mode : modes) {  // best first
      const double score = mode.density / model.alpha;
      const Pose world_from_model = WorldFromModel(model, mode);
      if (score < options_.min_score) break;
      const bool same_as_better = std::any_of(out.begin(), out.end(), [&](const Detection& d) {
        return d.world_from_model.TranslationDistanceTo(world_from_model) <
               options_.same_instance_fraction * model.extent_m;
      });
      if (same_as_better) continue;
      out.push_back({model.obj_id, world_from_model, score, mode.density, score, false, {}});
      if (int(out.size()) >= options_.max_detections_per_object) break;
    }
  });
  std::vector<Detection> detections;
  std::vector<int> model_of;  // index into models_ per detection
  for (std::size_t c = 0; c < per_candidate.size(); ++c)
    for (Detection& d : per_candidate[c]) {
      detections.push_back(std::move(d));
      model_of.push_back(candidates[c]);
    }
  double verification_s = 0;
  if (verify) {
    std::vector<Hypothesis> hypotheses;
    for (std::size_t i = 0; i < detections.size(); ++i)
      hypotheses.push_back({model_of[i], detections[i].world_from_model});
    std::vector<Detection> kept;
    for (SelectedDetection& s :
         VerifyAndSelect(objects_, hypotheses, views, selection_, &verification_s)) {
      Detection d = std::move(detections[s.hypothesis]);
      d.world_from_model = s.verification.world_from_model;
      d.score = s.score;
      d.verified = true;
      d.verification = std::move(s.verification);
      kept.push_back(std::move(d));
    }
    detections = std::move(kept);
  }
  std::stable_sort(detections.begin(), detections.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  if (stats) {
    stats->candidates = int(candidates.size());
    stats->cost = CorrelationCost();
    for (const CorrelationCost& cost : costs) stats->cost.Add(cost);
    stats->verified = verify ? int(model_of.size()) : 0;
    stats->verification_s = verification_s;
    stats->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return detections;
}

// ---------------------------------------------------------------------------------------------
// Calibration

double ThresholdFromScores(const std::vector<double>& true_scores,
                           const std::vector<double>& false_scores) {
  if (true_scores.empty())  // no false score passes (0 without any score: not calibrated)
    return false_scores.empty() ? 0 : *std::max_element(false_scores.begin(), false_scores.end());
  const double true_q10 = Quantile(true_scores, 0.10);
  if (false_scores.empty()) return 0.5 * true_q10;
  const double false_q99 = Quantile(false_scores, 0.99);
  if (true_q10 > false_q99) return std::sqrt(true_q10 * false_q99);
  // Overlapping: the best Youden's J within [q10 true, q99 false]; ties go to the lowest.
  std::vector<double> candidates = {true_q10, false_q99};
  for (const auto* scores : {&true_scores, &false_scores})
    for (double v : *scores)
      if (v >= true_q10 && v <= false_q99) candidates.push_back(v);
  std::sort(candidates.begin(), candidates.end());
  double kappa = 0, best_j = -2;
  for (double threshold : candidates) {
    if (threshold <= 0) continue;
    const double j = FractionAtLeast(true_scores, threshold) -
                     FractionAtLeast(false_scores, threshold * (1 + 1e-12));
    if (j > best_j) {
      best_j = j;
      kappa = threshold;
    }
  }
  return kappa;
}

CalibrationSummary CalibrateThresholds(std::vector<ObjectModel>* models,
                                       const std::vector<CalibrationScene>& views,
                                       const RecognizerOptions& options) {
  POSEBENCH_CHECK(models != nullptr);
  CalibrationSummary summary;
  if (models->empty()) return summary;
  const Recognizer recognizer(*models, [&] {
    RecognizerOptions single = options;
    single.threads = 1;  // the views run in parallel instead
    return single;
  }());
  const int words = int(models->front().words.size());
  // Per view: the true score, and one false score (the best wrong mode) per model.
  std::vector<double> true_by_view(views.size(), 0);
  std::vector<std::vector<double>> false_by_view(views.size());
  ParallelFor(int(views.size()), options.threads, [&](int v) {
    const CalibrationScene& view = views[std::size_t(v)];
    POSEBENCH_CHECK(view.views.size() == view.cam_from_model.size());
    SceneModel scene(options.kind, words, options);
    for (std::size_t i = 0; i < view.views.size(); ++i)  // world = the model frame
      scene.AddFrame(view.views[i], view.cam_from_model[i].Inverse());
    for (int m = 0; m < int(models->size()); ++m) {
      const ObjectModel& model = (*models)[std::size_t(m)];
      const int complexity = std::max(1, model.ComponentCount());
      const std::vector<Mode> modes = recognizer.Correlate(model, scene);
      double best_true = 0, best_false = 0;
      for (const Mode& mode : modes) {
        const Pose world_from_model = Recognizer::WorldFromModel(model, mode);
        const bool right = m == view.model_index &&
                           world_from_model.TranslationDistanceTo(Pose::Identity()) <
                               kCalibrationMaxTranslationM &&
                           world_from_model.RotationAngleTo(Pose::Identity()) <
                               kCalibrationMaxRotationDeg * kDegToRad;
        const double normalised = mode.density / complexity;
        if (right)
          best_true = std::max(best_true, normalised);
        else
          best_false = std::max(best_false, normalised);
      }
      if (m == view.model_index) true_by_view[std::size_t(v)] = best_true;
      if (best_false > 0) false_by_view[std::size_t(v)].push_back(best_false);
    }
  });
  std::vector<double> true_scores = true_by_view, false_scores;
  for (const auto& list : false_by_view)
    false_scores.insert(false_scores.end(), list.begin(), list.end());
  summary.true_scores = int(true_scores.size());
  summary.false_scores = int(false_scores.size());
  summary.true_q10 = Quantile(true_scores, 0.10);
  summary.false_q99 = Quantile(false_scores, 0.99);
  const double kappa = ThresholdFromScores(true_scores, false_scores);
  summary.kappa = kappa;
  for (ObjectModel& model : *models) model.alpha = kappa * std::max(1, model.ComponentCount());
  summary.train_true_positive_rate = FractionAtLeast(true_scores, kappa);
  summary.train_false_positive_rate =
      false_scores.empty() ? 0 : FractionAtLeast(false_scores, kappa * (1 + 1e-12));
  return summary;
}

RecognizerOptions ApplyModelSettings(const std::vector<ObjectModel>& models,
                                     RecognizerOptions options) {
  if (models.empty()) return options;
  const ObjectModel& first = models.front();
  for (const ObjectModel& model : models) {
    if (!SameFrontEnd(model, first))
      throw InputError("object models " + std::to_string(first.obj_id) + " and " +
                       std::to_string(model.obj_id) +
                       " were trained with different settings (method, word ratio or SIFT "
                       "contrast threshold)");
  }
  options.kind = first.kind;
  options.max_word_ratio = first.max_word_ratio;
  options.keypoints.sift_contrast_threshold = first.sift_contrast_threshold;
  options.global_features = first.global_words > 0;
  if (options.global_features && first.global_words != options.global.Words())
    throw InputError("object model " + std::to_string(first.obj_id) + " has " +
                     std::to_string(first.global_words) + " global words, this build makes " +
                     std::to_string(options.global.Words()));
  options.shape_keypoints = first.shape_words > 0;
  if (options.shape_keypoints && first.shape_words != options.shape.Words())
    throw InputError("object model " + std::to_string(first.obj_id) + " has " +
                     std::to_string(first.shape_words) + " shape words, this build makes " +
                     std::to_string(options.shape.Words()));
  return options;
}

// ---------------------------------------------------------------------------------------------
// Files

std::filesystem::path ObjectModelPath(const std::filesystem::path& models_dir, int obj_id) {
  return models_dir / ("obj_" + Id06(obj_id) + ".pbmodel");
}

std::filesystem::path VocabularyPathIn(const std::filesystem::path& models_dir) {
  return models_dir / "vocabulary.pbvocab";
}

namespace {

// Floats are enough for the mixtures (1e-7 relative) and halve the file.
void PutGaussian(BinaryWriter& out, const PoseGaussian& g) {
  out.F64(g.weight);
  const Eigen::Quaterniond& q = g.mean.rotation();
  out.F64(q.w());
  out.F64(q.x());
  out.F64(q.y());
  out.F64(q.z());
  for (int i = 0; i < 3; ++i) out.F64(g.mean.translation()(i));
  for (int r = 0; r < 6; ++r)
    for (int c = r; c < 6; ++c) out.F32(float(g.covariance(r, c)));
}

PoseGaussian GetGaussian(BinaryReader& in) {
  PoseGaussian g;
  g.weight = in.F64();
  const double w = in.F64(), x = in.F64(), y = in.F64(), z = in.F64();
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) t(i) = in.F64();
  for (int r = 0; r < 6; ++r)
    for (int c = r; c < 6; ++c) g.covariance(r, c) = g.covariance(c, r) = in.F32();
  const Eigen::Quaterniond q(w, x, y, z);
  if (!(g.weight > 0) || !std::isfinite(g.weight) || !(std::abs(q.norm() - 1) < 1e-6) ||
      !t.allFinite() || !g.covariance.allFinite())
    throw InputError(in.path(),
                     "corrupt: a mixture component is not valid (weight, rotation or covariance)");
  g.mean = Pose(q, t);
  return g;
}

std::string EncodeModel(const ObjectModel& model) {
  BinaryWriter out;
  out.I32(model.obj_id);
  out.String(model.name);
  out.String(std::string(MixtureKindName(model.kind)));
  for (int i = 0; i < 3; ++i) out.F64(model.model_from_reference.translation()(i));
  out.F64(model.extent_m);
  out.I32(model.training_frames);
  out.I32(model.training_poses);
  out.I32(model.training_votes);
  out.F64(model.alpha);
  out.U64(model.vocabulary_checksum);
  out.F64(model.max_word_ratio);
  out.F64(model.sift_contrast_threshold);
  WriteSurface(model.surface, out);
  out.U32(std::uint32_t(model.words.size()));
  for (const PoseMixture& mixture : model.words) {
    out.U32(std::uint32_t(mixture.components().size()));
    for (const PoseGaussian& g : mixture.components()) PutGaussian(out, g);
  }
  return out.bytes();
}

}  // namespace

std::size_t ObjectModel::FileBytes() const {
  // The container adds its magic, kind, version, size and checksum (binary_io.h).
  return EncodeModel(*this).size() + 10 + 4 + std::strlen(kModelKind) + 4 + 8 + 8;
}

int LimitModelBytes(ObjectModel* model, std::size_t max_bytes) {
  POSEBENCH_CHECK(model != nullptr);
  const std::size_t bytes = model->FileBytes();
  if (max_bytes == 0 || bytes <= max_bytes) return 0;
  // PutGaussian: weight, quaternion, translation (f64), the upper triangle of the covariance (f32).
  constexpr std::size_t kComponentBytes = 8 + 4 * 8 + 3 * 8 + 21 * 4;
  const std::size_t excess = bytes - max_bytes;
  struct Entry {
    double weight;
    std::size_t word, index;
  };
  std::vector<Entry> entries;
  for (std::size_t w = 0; w < model->words.size(); ++w)
    for (std::size_t i = 0; i < model->words[w].components().size(); ++i)
      entries.push_back({model->words[w].components()[i].weight, w, i});
  const std::size_t drop =
      std::min(entries.size(), (excess + kComponentBytes - 1) / kComponentBytes);
  std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    if (a.weight != b.weight) return a.weight < b.weight;
    if (a.word != b.word) return a.word > b.word;
    return a.index > b.index;
  });
  std::vector<std::vector<char>> dropped(model->words.size());
  for (std::size_t w = 0; w < model->words.size(); ++w)
    dropped[w].assign(model->words[w].components().size(), 0);
  for (std::size_t k = 0; k < drop; ++k) dropped[entries[k].word][entries[k].index] = 1;
  for (std::size_t w = 0; w < model->words.size(); ++w) {
    std::vector<PoseGaussian> kept;
    for (std::size_t i = 0; i < model->words[w].components().size(); ++i)
      if (!dropped[w][i]) kept.push_back(model->words[w].components()[i]);
    model->words[w].SetComponents(std::move(kept));
  }
  return int(drop);
}

void SaveObjectModel(const ObjectModel& model, const std::filesystem::path& path) {
  WriteBinaryFile(path, kModelKind, kObjectModelFormatVersion, EncodeModel(model));
}

ObjectModel LoadObjectModel(const std::filesystem::path& path) {
  const std::string payload = ReadBinaryFile(path, kModelKind, kObjectModelFormatVersion);
  BinaryReader in(payload, path);
  ObjectModel model;
  model.obj_id = in.I32();
  model.name = in.String();
  const std::string kind = in.String();
  const auto parsed = ParseMixtureKind(kind);
  if (!parsed) throw InputError(path, "unknown mixture kind '" + kind + "'");
  model.kind = *parsed;
  Eigen::Vector3d c;
  for (int i = 0; i < 3; ++i) c(i) = in.F64();
  model.model_from_reference = Pose(Eigen::Quaterniond::Identity(), c);
  model.extent_m = in.F64();
  model.training_frames = in.I32();
  model.training_poses = in.I32();
  if (model.training_poses < 1 || model.training_poses > model.training_frames + 1)
    throw InputError(path, "corrupt: implausible number of training poses");
  model.training_votes = in.I32();
  model.alpha = in.F64();
  model.vocabulary_checksum = in.U64();
  model.max_word_ratio = in.F64();
  model.sift_contrast_threshold = in.F64();
  model.surface = ReadSurface(in);
  const std::uint32_t words = in.U32();
  if (words == 0 || words > 1000000) throw InputError(path, "corrupt: implausible number of words");
  model.words.assign(words, PoseMixture(model.kind));
  for (PoseMixture& mixture : model.words) {
    const std::uint32_t count = in.U32();
    if (count > in.remaining()) throw InputError(path, "corrupt: truncated mixture");
    std::vector<PoseGaussian> components;
    components.reserve(count);
    // A component that fails its checks (a covariance that is not positive definite) is an
    // error of this file: its message gets the path.
    try {
      for (std::uint32_t i = 0; i < count; ++i) components.push_back(GetGaussian(in));
      mixture.SetComponents(std::move(components));
    } catch (const InputError& error) {
      if (std::string_view(error.what()).starts_with(path.string())) throw;
      throw InputError(path, std::string("corrupt: ") + error.what());
    }
  }
  in.ExpectEnd();
  return model;
}

ModelSet LoadModelSet(const std::filesystem::path& models_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(models_dir, ec))
    throw InputError(models_dir, "not a models folder (posebench train --out writes one)");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(models_dir, ec))
    if (entry.path().extension() == ".pbmodel") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(models_dir, "no object models (*.pbmodel) in the folder");
  const fs::path vocabulary_path = VocabularyPathIn(models_dir);
  if (!fs::exists(vocabulary_path, ec))
    throw InputError(vocabulary_path, "missing: a models folder holds its vocabulary");
  ModelSet set{Vocabulary::Load(vocabulary_path), {}};
  if (set.vocabulary.descriptor_size() != kSiftDescriptorSize)
    throw InputError(vocabulary_path,
                     "its words have " + std::to_string(set.vocabulary.descriptor_size()) +
                         " numbers, SIFT descriptors " + std::to_string(kSiftDescriptorSize));
  const std::uint64_t checksum = VocabularyChecksum(set.vocabulary);
  for (const fs::path& file : files) {
    ObjectModel model = LoadObjectModel(file);
    if (model.vocabulary_checksum != checksum)
      throw InputError(file, "made with another vocabulary than " + vocabulary_path.string());
    // The words beyond the vocabulary's are the global features' and the shape keypoints' (all
    // of either, or none; the two counts differ, so the sum tells which).
    const int extra_words = int(model.words.size()) - set.vocabulary.size();
    const int global = GlobalFeatureOptions().Words(), shape = ShapeKeypointOptions().Words();
    if (extra_words != 0 && extra_words != global && extra_words != shape &&
        extra_words != global + shape)
      throw InputError(file, "has " + std::to_string(model.words.size()) +
                                 " words, the vocabulary " + std::to_string(set.vocabulary.size()) +
                                 (" (+" + std::to_string(global) + " with global features, +" +
                                  std::to_string(shape) + " with shape keypoints)"));
    model.global_words = extra_words == global || extra_words == global + shape ? global : 0;
    model.shape_words = extra_words == shape || extra_words == global + shape ? shape : 0;
    // One folder, one front end (ApplyModelSettings): a file that differs is named here.
    if (!set.models.empty() && !SameFrontEnd(model, set.models.front()))
      throw InputError(file,
                       "trained with other settings (method, word ratio, SIFT contrast "
                       "threshold, global features or shape keypoints) than " +
                           files.front().string());
    set.models.push_back(std::move(model));
  }
  std::sort(set.models.begin(), set.models.end(),
            [](const ObjectModel& a, const ObjectModel& b) { return a.obj_id < b.obj_id; });
  for (std::size_t i = 1; i < set.models.size(); ++i)
    if (set.models[i].obj_id == set.models[i - 1].obj_id)
      throw InputError(models_dir, "two models of obj_id " + std::to_string(set.models[i].obj_id));
  for (const ObjectModel& model : set.models)
    if (model.kind != set.models.front().kind)
      throw InputError(models_dir, "holds models of different methods (mog6d and mopg)");
  return set;
}

}  // namespace posebench::recognizer
