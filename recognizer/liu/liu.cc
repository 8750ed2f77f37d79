// Seed 003's recognition (recognizer/liu/liu.h): scene spheres, descriptors, nearest entries,
// 6-D voting with the tau quantile, verification.
#include "recognizer/liu/liu.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <numeric>

#include <opencv2/flann.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "core/random.h"
#include "core/util.h"
#include "recognizer/features/support_plane.h"
#include "recognizer/liu/liu_sampling.h"
#include "recognizer/vocabulary/vocabulary.h"  // ScopedOpenCvRng

namespace posebench::recognizer {

LiuOptions::LiuOptions() {
  selection.min_fit = 0.8;  // the paper's overlap threshold (sec. 3.4)
}

void LiuOptions::Check() const {
  if (keypoints < 1) throw InputError("--liu-keypoints: must be >= 1");
  if (sampling != "fps" && sampling != "random")
    throw InputError("--liu-sampling: must be fps or random, got '" + sampling + "'");
  if (neighbors < 1 || neighbors > 256) throw InputError("liu neighbors: must be in 1..256");
  if (!(tau >= 0 && tau < 1)) throw InputError("liu tau: must be in [0, 1)");
  if (!(translation_bin_fraction > 0) || !(rotation_bin_deg > 0 && rotation_bin_deg <= 360))
    throw InputError("liu: impossible cell sizes");
  if (max_cells < 1 || verify_hypotheses < 1 || hypotheses_per_place < 0)
    throw InputError("liu: impossible candidate counts");
  if (!(plane_distance_m > 0)) throw InputError("liu: the plane distance must be > 0");
  if (frames < 1) throw InputError("--liu-frames: must be >= 1");
  if (prescreen_views < 1) throw InputError("liu: prescreen views must be >= 1");
  if (flann_trees < 1 || flann_checks < 1) throw InputError("liu: impossible FLANN settings");
  selection.Check();
  if (threads < 0) throw InputError("liu threads: must be >= 0");
}

namespace {

struct Vote {
  Eigen::Vector3f center_in_world;
  Eigen::Quaternionf world_from_model;
  float weight;
};

// ZYX Euler angles (yaw about z, pitch about y, roll about x) of a rotation: the paper's
// parameterization of the 6-D space.
Eigen::Vector3f YawPitchRoll(const Eigen::Matrix3f& r) {
  return {std::atan2(r(1, 0), r(0, 0)), std::asin(std::clamp(-r(2, 0), -1.0f, 1.0f)),
          std::atan2(r(2, 1), r(2, 2))};
}

using CellKey = std::array<int, 6>;

}  // namespace

struct LiuRecognizer::Impl {
  LiuModelSet models;
  LiuOptions options;
  LiuNetwork network;
  std::vector<std::unique_ptr<cv::flann::Index>> indices;
  std::vector<VerifiedObject> objects;

  Impl(LiuModelSet m, LiuOptions o)
      : models(std::move(m)), options(std::move(o)), network(models.encoder) {
    for (const LiuObject& object : models.objects) {
      // cv::flann's k-d forest draws from cv::theRNG(): seeded per object, so the trees and the
      // approximate neighbours are the same in every run and thread.
      const ScopedOpenCvRng rng(0x6c6975ULL + std::uint64_t(object.obj_id));
      if (options.exact_search)
        indices.push_back(
            std::make_unique<cv::flann::Index>(object.descriptors, cv::flann::LinearIndexParams()));
      else
        indices.push_back(std::make_unique<cv::flann::Index>(
            object.descriptors, cv::flann::KDTreeIndexParams(options.flann_trees)));
    }
    for (const LiuObject& object : models.objects)
      objects.push_back(
          {object.obj_id, &object.surface, PrincipalAxes(object.surface), object.extent_m});
  }

  // The scene pixels a sphere may use: valid, and above the support plane when one is found.
  cv::Mat Keep(const OrganizedCloud& cloud) const {
    if (!options.remove_plane) return cv::Mat();
    std::vector<Eigen::Vector3f> sample;
    for (int v = 0; v < cloud.height; v += 4)
      for (int u = 0; u < cloud.width; u += 4)
        if (cloud.valid[std::size_t(cloud.pixel(u, v))])
          sample.push_back(cloud.points[std::size_t(cloud.pixel(u, v))]);
    if (sample.size() < 100) return cv::Mat();
    const auto plane = FitSupportPlane(sample, options.plane_distance_m);
    if (!plane) return cv::Mat();
    cv::Mat keep(cloud.height, cloud.width, CV_8U, cv::Scalar(0));
    const Eigen::Vector3f n = plane->head<3>();
    for (int p = 0; p < cloud.width * cloud.height; ++p)
      if (cloud.valid[std::size_t(p)] &&
          n.dot(cloud.points[std::size_t(p)]) + (*plane)(3) > options.plane_distance_m)
        keep.ptr<std::uint8_t>(p / cloud.width)[p % cloud.width] = 1;
    return keep;
  }

  // One voting frame: its spheres' votes for every object (world frame).
  void VoteFrame(const DepthView& view, std::uint64_t seed, std::vector<std::vector<Vote>>* votes,
                 LiuStats* stats) const {
    auto start = std::chrono::steady_clock::now();
    const LiuSampling& sampling = models.sampling;
    const OrganizedCloud cloud = ComputeOrganizedCloud(view.depth_m, view.intrinsics,
                                                       sampling.min_depth_m, sampling.max_depth_m);
    const cv::Mat keep = Keep(cloud);
    stats->cloud_s += SecondsSince(start);
    start = std::chrono::steady_clock::now();
    const LiuViewSpheres spheres =
        CutViewSpheres(cloud, view.color_bgr, view.intrinsics, keep, sampling, options.keypoints,
                       options.sampling, false, seed);
    const int count = int(spheres.keypoints.size());
    stats->keypoints += count;
    stats->sampling_s += SecondsSince(start);
    if (count == 0) return;
    start = std::chrono::steady_clock::now();
    std::vector<std::size_t> begin(std::size_t(count) + 1, 0);
    for (int i = 0; i < count; ++i)
      begin[std::size_t(i) + 1] =
          begin[std::size_t(i)] + std::size_t(spheres.counts[std::size_t(i)]) * kLiuPointFeatures;
    const int d = network.config().descriptor;
    cv::Mat descriptors(count, d, CV_32F);
    constexpr int kChunk = 64;
    ParallelFor((count + kChunk - 1) / kChunk, options.threads, [&](int c) {
      for (int i = c * kChunk; i < std::min(count, (c + 1) * kChunk); ++i)
        network.Describe(
            std::span<const float>(spheres.features)
                .subspan(begin[std::size_t(i)], begin[std::size_t(i) + 1] - begin[std::size_t(i)]),
            spheres.counts[std::size_t(i)],
            std::span<float>(descriptors.ptr<float>(i), std::size_t(d)));
    });
    stats->encoder_s += SecondsSince(start);

    const auto voting_start = std::chrono::steady_clock::now();
    std::vector<double> task_s(models.objects.size(), 0);
    const Pose world_from_cam = view.cam_from_world.Inverse();
    const Eigen::Quaternionf world_from_cam_q(world_from_cam.RotationMatrix().cast<float>());
    const std::size_t objects_count = models.objects.size();
    std::vector<std::vector<Vote>> frame_votes(objects_count);
    ParallelFor(int(objects_count), options.threads, [&](int m) {
      const auto task_start = std::chrono::steady_clock::now();
      const LiuObject& object = models.objects[std::size_t(m)];
      const int k = std::min(options.neighbors, object.descriptors.rows);
      cv::Mat nearest(count, k, CV_32S), distance2(count, k, CV_32F);
      indices[std::size_t(m)]->knnSearch(descriptors, nearest, distance2, k,
                                         cv::flann::SearchParams(options.flann_checks));
      std::vector<Vote>& out = frame_votes[std::size_t(m)];
      for (int i = 0; i < count; ++i) {
        const Eigen::Quaternionf cam_from_ray = spheres.ray_from_cam[std::size_t(i)].conjugate();
        const Eigen::Vector3f& s = spheres.keypoints_in_cam[std::size_t(i)];
        for (int j = 0; j < k; ++j) {
          const int e = nearest.at<int>(i, j);
          if (e < 0 || e >= object.descriptors.rows) continue;
          const float distance = std::sqrt(std::max(0.0f, distance2.at<float>(i, j)));
          if (object.search_radius > 0 && distance > object.search_radius) continue;
          const Eigen::Vector3f center_in_cam =
              s + cam_from_ray * object.center_offset_in_ray[std::size_t(e)];
          const Eigen::Quaternionf cam_from_model =
              cam_from_ray * object.ray_from_model[std::size_t(e)];
          out.push_back({(world_from_cam * center_in_cam.cast<double>()).cast<float>(),
                         (world_from_cam_q * cam_from_model).normalized(), std::exp(-distance)});
        }
      }
      task_s[std::size_t(m)] = SecondsSince(task_start);
    });
    for (std::size_t m = 0; m < objects_count; ++m) {
      stats->votes += (long long)frame_votes[m].size();
      (*votes)[m].insert((*votes)[m].end(), frame_votes[m].begin(), frame_votes[m].end());
    }
    stats->search_s += SecondsSince(voting_start);
    stats->voting_cpu_s += std::accumulate(task_s.begin(), task_s.end(), 0.0);
  }

  // The candidate poses of one object: its votes summed in 6-D cells, the cells above the tau
  // quantile of the cell weights, best first (at most max_cells).
  std::vector<Pose> Candidates(std::size_t m, const std::vector<Vote>& votes, int* cells) const {
    const LiuObject& object = models.objects[m];
    const float bin_t = float(options.translation_bin_fraction * object.diameter_m);
    const float bin_r = float(options.rotation_bin_deg * std::numbers::pi / 180);
    std::vector<std::pair<CellKey, std::size_t>> keyed;
    keyed.reserve(votes.size());
    for (std::size_t v = 0; v < votes.size(); ++v) {
      const Eigen::Vector3f c = votes[v].center_in_world / bin_t;
      const Eigen::Vector3f a = YawPitchRoll(votes[v].world_from_model.toRotationMatrix()) / bin_r;
      keyed.push_back({{int(std::floor(c.x())), int(std::floor(c.y())), int(std::floor(c.z())),
                        int(std::floor(a.x())), int(std::floor(a.y())), int(std::floor(a.z()))},
                       v});
    }
    std::sort(keyed.begin(), keyed.end());
    struct Cell {
      CellKey key;
      double weight = 0;
      Eigen::Vector3d center = Eigen::Vector3d::Zero();
      std::size_t top = 0;  // the cell's heaviest vote
      Eigen::Vector4d rotation = Eigen::Vector4d::Zero();
    };
    std::vector<Cell> grid;
    for (std::size_t i = 0; i < keyed.size();) {
      Cell cell;
      cell.key = keyed[i].first;
      std::size_t j = i;
      cell.top = keyed[i].second;
      for (; j < keyed.size() && keyed[j].first == cell.key; ++j)
        if (votes[keyed[j].second].weight > votes[cell.top].weight) cell.top = keyed[j].second;
      const Eigen::Quaternionf& top = votes[cell.top].world_from_model;
      for (std::size_t q = i; q < j; ++q) {
        const Vote& vote = votes[keyed[q].second];
        cell.weight += vote.weight;
        cell.center += double(vote.weight) * vote.center_in_world.cast<double>();
        // Quaternions averaged on the top vote's side of the double cover.
        const double sign = top.dot(vote.world_from_model) < 0 ? -1 : 1;
        cell.rotation += sign * double(vote.weight) * vote.world_from_model.coeffs().cast<double>();
      }
      grid.push_back(cell);
      i = j;
    }
    *cells += int(grid.size());
    std::sort(grid.begin(), grid.end(), [](const Cell& a, const Cell& b) {
      return a.weight != b.weight ? a.weight > b.weight : a.key < b.key;
    });
    // tau: the lowest tau of the cells rejected; a cell tied with the last kept one stays.
    std::size_t kept = std::size_t(std::ceil((1 - options.tau) * double(grid.size())));
    while (kept > 0 && kept < grid.size() && grid[kept].weight == grid[kept - 1].weight) ++kept;
    kept = std::min(kept, std::size_t(options.max_cells));
    std::vector<Pose> poses;
    for (std::size_t c = 0; c < kept; ++c) {
      const Cell& cell = grid[c];
      Eigen::Quaterniond q;
      q.coeffs() = cell.rotation.normalized();
      const Eigen::Matrix3d r = q.toRotationMatrix();
      const Eigen::Vector3d center = cell.center / cell.weight;
      poses.push_back(Pose(r, center - r * object.center_in_model.cast<double>()));
    }
    return poses;
  }
};

LiuRecognizer::LiuRecognizer(LiuModelSet models, LiuOptions options) {
  options.Check();
  models.sampling.Check();
  impl_ = std::make_unique<Impl>(std::move(models), std::move(options));
}
LiuRecognizer::~LiuRecognizer() = default;
LiuRecognizer::LiuRecognizer(LiuRecognizer&&) noexcept = default;
LiuRecognizer& LiuRecognizer::operator=(LiuRecognizer&&) noexcept = default;
const LiuModelSet& LiuRecognizer::models() const { return impl_->models; }

std::vector<Detection> LiuRecognizer::Recognize(std::span<const DepthView> views,
                                                LiuStats* stats) const {
  const auto start = std::chrono::steady_clock::now();
  const LiuOptions& options = impl_->options;
  LiuStats total;
  const std::size_t models = impl_->models.objects.size();
  if (views.empty() || models == 0) {
    if (stats) *stats = total;
    return {};
  }
  const std::vector<DepthView> voting = SpreadViews(views, options.frames);
  const std::vector<DepthView> prescreen_views = SpreadViews(views, options.prescreen_views);
  std::vector<std::vector<Vote>> votes(models);
  for (std::size_t f = 0; f < voting.size(); ++f)
    impl_->VoteFrame(voting[f], DeriveSeed(options.seed, 0x6b6579ULL, f), &votes, &total);

  auto stage_start = std::chrono::steady_clock::now();
  std::vector<std::vector<Pose>> poses(models);
  std::vector<std::vector<std::size_t>> chosen(models);
  std::vector<int> cells(models, 0);
  std::vector<double> cells_s(models, 0), prescreen_s(models, 0);
  ParallelFor(int(models), options.threads, [&](int mi) {
    const std::size_t m = std::size_t(mi);
    const auto task_start = std::chrono::steady_clock::now();
    poses[m] = impl_->Candidates(m, votes[m], &cells[m]);
    cells_s[m] = SecondsSince(task_start);
  });
  total.cells_s = SecondsSince(stage_start);
  total.voting_cpu_s += std::accumulate(cells_s.begin(), cells_s.end(), 0.0);
  stage_start = std::chrono::steady_clock::now();
  ParallelFor(int(models), options.threads, [&](int mi) {
    const std::size_t m = std::size_t(mi);
    const auto task_start = std::chrono::steady_clock::now();
    chosen[m] =
        PrescreenBest(impl_->objects[m], poses[m], prescreen_views, options.selection.prescreen,
                      options.verify_hypotheses, options.hypotheses_per_place);
    prescreen_s[m] = SecondsSince(task_start);
  });
  std::vector<Hypothesis> hypotheses;
  for (std::size_t m = 0; m < models; ++m) {
    total.cells += cells[m];
    total.candidates += int(poses[m].size());
    for (const std::size_t h : chosen[m]) hypotheses.push_back({int(m), poses[m][h]});
  }
  SelectionOptions selection = options.selection;
  selection.threads = options.threads;
  std::vector<Detection> detections;
  double refinement_cpu_s = 0;
  for (SelectedDetection& s :
       VerifyAndSelect(impl_->objects, hypotheses, views, selection, &refinement_cpu_s)) {
    const Hypothesis& h = hypotheses[s.hypothesis];
    Detection d;
    d.obj_id = impl_->models.objects[std::size_t(h.object)].obj_id;
    d.world_from_model = s.verification.world_from_model;
    d.score = s.score;
    d.verified = true;
    d.verification = std::move(s.verification);
    detections.push_back(std::move(d));
  }
  total.verified = int(hypotheses.size());
  total.verification_s = SecondsSince(stage_start);
  total.verification_cpu_s =
      refinement_cpu_s + std::accumulate(prescreen_s.begin(), prescreen_s.end(), 0.0);
  total.seconds = SecondsSince(start);
  if (stats) *stats = total;
  return detections;
}

namespace {

class LiuSession : public SceneSession {
 public:
  explicit LiuSession(const LiuRecognizer& recognizer) : recognizer_(recognizer) {}
  void AddFrame(const RgbdFrame& frame, const Pose& cam_from_world,
                FrameSeconds* seconds) override {
    views_.push_back({frame.depth_m, frame.color_bgr, frame.intrinsics, cam_from_world});
    if (seconds) *seconds = {};
  }
  std::vector<Detection> Recognize(RecognitionSeconds* seconds) override {
    LiuStats stats;
    std::vector<Detection> detections = recognizer_.Recognize(views_, &stats);
    if (seconds) *seconds = {stats.seconds, stats.voting_cpu_s, 0, stats.verification_cpu_s};
    return detections;
  }

 private:
  const LiuRecognizer& recognizer_;
  std::vector<DepthView> views_;
};

class LiuMethod : public Method {
 public:
  LiuMethod(LiuModelSet models, LiuOptions options)
      : recognizer_(std::move(models), std::move(options)) {}
  std::string name() const override { return "liu"; }
  int model_count() const override { return int(recognizer_.models().objects.size()); }
  std::unique_ptr<SceneSession> NewScene() const override {
    return std::make_unique<LiuSession>(recognizer_);
  }

 private:
  LiuRecognizer recognizer_;
};

}  // namespace

std::unique_ptr<Method> MakeLiuMethod(LiuModelSet models, LiuOptions options) {
  return std::make_unique<LiuMethod>(std::move(models), std::move(options));
}

}  // namespace posebench::recognizer
