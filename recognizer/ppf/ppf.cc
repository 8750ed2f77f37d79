#include "recognizer/ppf/ppf.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>

#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <Eigen/Geometry>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rgbd_frame.h"
#include "core/util.h"
#include "recognizer/features/organized_cloud.h"
#include "recognizer/features/support_plane.h"
#include "recognizer/model_files/binary_io.h"

namespace posebench::recognizer {
namespace fs = std::filesystem;
namespace {

constexpr char kPpfModelKind[] = "ppf model";
constexpr float kPi = std::numbers::pi_v<float>;

// The rotation taking `normal` to +x (Drost's T_{m->g} without the translation).
Eigen::Matrix3f RotationToX(const Eigen::Vector3f& normal) {
  return Eigen::Quaternionf::FromTwoVectors(normal, Eigen::Vector3f::UnitX()).toRotationMatrix();
}

// The angle of `point` about the x axis of the frame (reference at the origin, normal along x):
// from +y toward +z.
float AlphaOf(const Eigen::Matrix3f& rotation_to_x, const Eigen::Vector3f& reference,
              const Eigen::Vector3f& point) {
  const Eigen::Vector3f v = rotation_to_x * (point - reference);
  return std::atan2(v.z(), v.y());
}

// The continuous feature (distance / distance step, then the three angles / angle step).
struct Feature {
  std::array<float, 4> bins;  // in units of steps
};

bool Describe(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1, const Eigen::Vector3f& p2,
              const Eigen::Vector3f& n2, float distance_step, float angle_step, Feature* f) {
  const Eigen::Vector3f d = p2 - p1;
  const float distance = d.norm();
  if (!(distance > 1e-6f)) return false;
  const Eigen::Vector3f u = d / distance;
  const auto angle = [](float cosine) { return std::acos(std::clamp(cosine, -1.0f, 1.0f)); };
  f->bins = {distance / distance_step, angle(n1.dot(u)) / angle_step, angle(n2.dot(u)) / angle_step,
             angle(n1.dot(n2)) / angle_step};
  return true;
}

// The flat pair table of one model: key -> pairs (first point, alpha_m).
struct PairTable {
  int distance_bins = 0, angle_bins = 0;  // angle features in [0, pi]: angle_bins = bins / 2 + 1
  float distance_step = 0, angle_step = 0;
  struct Entry {
    std::uint32_t reference;
    float alpha;
  };
  std::vector<std::uint32_t> offsets;  // keys + 1
  std::vector<Entry> entries;
  std::vector<Eigen::Matrix3f> rotation_to_x;  // per sample point

  int Key(const std::array<int, 4>& q) const {
    return ((q[0] * angle_bins + q[1]) * angle_bins + q[2]) * angle_bins + q[3];
  }
  bool Quantize(const Feature& f, std::array<int, 4>* q) const {
    (*q)[0] = int(f.bins[0]);
    if ((*q)[0] >= distance_bins) return false;
    for (int k = 1; k < 4; ++k) (*q)[k] = std::min(int(f.bins[std::size_t(k)]), angle_bins - 1);
    return true;
  }
};

PairTable BuildTable(const PpfModel& model) {
  PairTable table;
  const SurfaceSample& s = model.sample;
  table.distance_step = float(model.sampling_m);
  table.angle_step = 2 * kPi / float(model.angle_bins);
  table.distance_bins = int(std::ceil(model.diameter_m / model.sampling_m)) + 1;
  table.angle_bins = model.angle_bins / 2 + 1;
  const std::size_t keys = std::size_t(table.distance_bins) * std::size_t(table.angle_bins) *
                           std::size_t(table.angle_bins) * std::size_t(table.angle_bins);
  for (std::size_t i = 0; i < s.size(); ++i)
    table.rotation_to_x.push_back(RotationToX(s.normals_in_model[i]));
  // Two passes (count, then fill) so the table is one array in key order.
  std::vector<std::uint32_t> counts(keys + 1, 0);
  std::vector<int> key_of(s.size() * s.size(), -1);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = 0; j < s.size(); ++j) {
      if (i == j) continue;
      Feature f;
      std::array<int, 4> q;
      if (!Describe(s.points_in_model[i], s.normals_in_model[i], s.points_in_model[j],
                    s.normals_in_model[j], table.distance_step, table.angle_step, &f) ||
          !table.Quantize(f, &q))
        continue;
      const int key = table.Key(q);
      key_of[i * s.size() + j] = key;
      ++counts[std::size_t(key) + 1];
    }
  table.offsets.assign(keys + 1, 0);
  for (std::size_t k = 0; k < keys; ++k) table.offsets[k + 1] = table.offsets[k] + counts[k + 1];
  table.entries.resize(table.offsets[keys]);
  std::vector<std::uint32_t> fill(table.offsets.begin(), table.offsets.end() - 1);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = 0; j < s.size(); ++j) {
      const int key = key_of[i * s.size() + j];
      if (key < 0) continue;
      table.entries[fill[std::size_t(key)]++] = {
          std::uint32_t(i),
          AlphaOf(table.rotation_to_x[i], s.points_in_model[i], s.points_in_model[j])};
    }
  return table;
}

// A scene frame's points with normals (camera frame), support plane removed.
struct ScenePoints {
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud{new pcl::PointCloud<pcl::PointNormal>};
  // The support plane removed, n . x + offset = 0 in the camera frame, the camera on the positive
  // side (n unit); none when no plane was found or removal is off.
  std::optional<Eigen::Vector4d> support_in_cam;
};

ScenePoints PrepareScene(const DepthView& view, const PpfOptions& options) {
  const OrganizedCloud organized = ComputeOrganizedCloud(view.depth_m, view.intrinsics,
                                                         options.min_depth_m, options.max_depth_m);
  pcl::PointCloud<pcl::PointNormal>::Ptr points(new pcl::PointCloud<pcl::PointNormal>);
  for (std::size_t i = 0; i < organized.points.size(); ++i) {
    if (!organized.valid[i]) continue;
    pcl::PointNormal q;
    q.x = organized.points[i].x();
    q.y = organized.points[i].y();
    q.z = organized.points[i].z();
    q.normal_x = organized.normals[i].x();
    q.normal_y = organized.normals[i].y();
    q.normal_z = organized.normals[i].z();
    q.curvature = 0;
    points->points.push_back(q);
  }
  points->width = std::uint32_t(points->points.size());
  points->height = 1;
  points->is_dense = true;

  ScenePoints out;
  if (options.remove_plane && points->points.size() > 100) {
    // RANSAC on a 1 cm sample.
    pcl::PointCloud<pcl::PointXYZ>::Ptr coarse(new pcl::PointCloud<pcl::PointXYZ>);
    {
      pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
      for (const pcl::PointNormal& p : points->points) xyz->points.emplace_back(p.x, p.y, p.z);
      xyz->width = std::uint32_t(xyz->points.size());
      xyz->height = 1;
      pcl::VoxelGrid<pcl::PointXYZ> grid;
      grid.setInputCloud(xyz);
      grid.setLeafSize(0.01f, 0.01f, 0.01f);
      grid.filter(*coarse);
    }
    std::vector<Eigen::Vector3f> sample;
    sample.reserve(coarse->points.size());
    for (const pcl::PointXYZ& p : coarse->points) sample.emplace_back(p.x, p.y, p.z);
    // Without a support nothing is removed.
    if (const auto plane = FitSupportPlane(sample, options.plane_distance_m)) {
      const Eigen::Vector3f n = plane->head<3>();
      const float offset = (*plane)(3);
      for (const pcl::PointNormal& p : points->points)
        if (n.dot(Eigen::Vector3f(p.x, p.y, p.z)) + offset > options.plane_distance_m)
          out.cloud->points.push_back(p);
      out.cloud->width = std::uint32_t(out.cloud->points.size());
      out.cloud->height = 1;
      out.cloud->is_dense = true;
      out.support_in_cam = Eigen::Vector4d(n.x(), n.y(), n.z(), offset);
      return out;
    }
  }
  out.cloud = points;
  return out;
}

// The scene voxel-sampled at the model's step, normals renormalized after PCL's averaging.
pcl::PointCloud<pcl::PointNormal>::Ptr SampleScene(const ScenePoints& scene, double voxel_m) {
  pcl::PointCloud<pcl::PointNormal>::Ptr out(new pcl::PointCloud<pcl::PointNormal>);
  if (scene.cloud->points.empty()) return out;
  pcl::VoxelGrid<pcl::PointNormal> grid;
  grid.setInputCloud(scene.cloud);
  const float leaf = float(voxel_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*out);
  pcl::PointCloud<pcl::PointNormal>::Ptr kept(new pcl::PointCloud<pcl::PointNormal>);
  for (pcl::PointNormal p : out->points) {
    Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z);
    const float norm = n.norm();
    if (!(norm > 0.3f)) continue;  // normals that disagree inside the voxel: an edge
    n /= norm;
    p.normal_x = n.x();
    p.normal_y = n.y();
    p.normal_z = n.z();
    kept->points.push_back(p);
  }
  kept->width = std::uint32_t(kept->points.size());
  kept->height = 1;
  kept->is_dense = true;
  return kept;
}

struct Vote {
  Pose cam_from_model;
  float votes = 0;
};

// The pose of Drost's vote: cam_from_model(x) = s_r + R_s^T Rx(alpha) R_m (x - m_r).
Pose VotePose(const Eigen::Matrix3f& scene_to_x, const Eigen::Vector3f& scene_reference,
              const Eigen::Matrix3f& model_to_x, const Eigen::Vector3f& model_reference,
              float alpha) {
  const Eigen::Matrix3f rotation =
      scene_to_x.transpose() * Eigen::AngleAxisf(alpha, Eigen::Vector3f::UnitX()) * model_to_x;
  const Eigen::Vector3f translation = scene_reference - rotation * model_reference;
  Eigen::Quaterniond q(rotation.cast<double>());
  q.normalize();
  return Pose(q, translation.cast<double>());
}

// Greedy clustering, most votes first: a vote joins the first cluster whose pose is within the
// tolerances of its seed (the cluster keeps its seed's pose: ICP refines it). Best clusters first.
std::vector<Vote> ClusterVotes(std::vector<Vote> votes, double translation_m, double rotation_rad,
                               int keep) {
  std::stable_sort(votes.begin(), votes.end(),
                   [](const Vote& a, const Vote& b) { return a.votes > b.votes; });
  std::vector<Vote> clusters;
  for (const Vote& v : votes) {
    bool joined = false;
    for (Vote& c : clusters)
      if (c.cam_from_model.TranslationDistanceTo(v.cam_from_model) < translation_m &&
          c.cam_from_model.RotationAngleTo(v.cam_from_model) < rotation_rad) {
        c.votes += v.votes;
        joined = true;
        break;
      }
    if (!joined) clusters.push_back(v);
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const Vote& a, const Vote& b) { return a.votes > b.votes; });
  if (int(clusters.size()) > keep) clusters.resize(std::size_t(keep));
  return clusters;
}

}  // namespace

void PpfOptions::Check() const {
  if (!(sampling_fraction >= 0.01 && sampling_fraction <= 0.2))
    throw InputError("ppf sampling_fraction: must be in [0.01, 0.2]");
  if (angle_bins < 6 || angle_bins > 180 || angle_bins % 2)
    throw InputError("ppf angle_bins: must be even, in [6, 180]");
  if (reference_stride < 1) throw InputError("ppf reference_stride: must be >= 1");
  if (max_pairs_per_key < 0) throw InputError("ppf max_pairs_per_key: must be >= 0");
  if (!(plane_distance_m > 0)) throw InputError("ppf plane_distance_m: must be > 0");
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
    throw InputError("ppf depth range: need 0 <= min_depth_m < max_depth_m");
  if (!(cluster_translation_fraction > 0) || !(cluster_rotation_deg > 0))
    throw InputError("ppf cluster tolerances: must be > 0");
  if (clusters_per_frame < 1) throw InputError("ppf clusters_per_frame: must be >= 1");
  if (frames < 1) throw InputError("--ppf-frames: must be >= 1");
  if (prescreen_views < 1) throw InputError("ppf prescreen_views: must be >= 1");
  if (verify_hypotheses < 1) throw InputError("--verify-modes: must be >= 1");
  if (hypotheses_per_place < 0) throw InputError("ppf hypotheses_per_place: must be >= 0");
  selection.Check();
  if (threads < 0) throw InputError("--threads: must be >= 0");
}

PpfModel TrainPpfModel(int obj_id, std::string name, const Mesh& mesh, const PpfOptions& options) {
  options.Check();
  PpfModel model;
  model.obj_id = obj_id;
  model.name = std::move(name);
  model.diameter_m = mesh.DiameterM();
  if (!(model.diameter_m > 0)) throw InputError(mesh.source_path, "the mesh has no extent");
  model.extent_m = double(mesh.BoundingBox().sizes().maxCoeff());
  model.sampling_m = options.sampling_fraction * model.diameter_m;
  model.angle_bins = options.angle_bins;
  model.sample = SampleSurface(mesh, model.sampling_m);
  model.surface = SampleSurface(mesh, DefaultSurfaceSpacingM(model.diameter_m));
  if (model.sample.size() < 3)
    throw InputError(mesh.source_path, "too few surface samples for point pair features");
  return model;
}

fs::path PpfModelPath(const fs::path& models_dir, int obj_id) {
  char name[32];
  std::snprintf(name, sizeof(name), "obj_%06d.ppfmodel", obj_id);
  return models_dir / name;
}

void SavePpfModel(const PpfModel& model, const fs::path& path) {
  BinaryWriter out;
  out.I32(model.obj_id);
  out.String(model.name);
  out.F64(model.diameter_m);
  out.F64(model.extent_m);
  out.F64(model.sampling_m);
  out.I32(model.angle_bins);
  WriteSurface(model.sample, out);
  WriteSurface(model.surface, out);
  WriteBinaryFile(path, kPpfModelKind, kPpfModelFormatVersion, out.bytes());
}

PpfModel LoadPpfModel(const fs::path& path) {
  const std::string payload = ReadBinaryFile(path, kPpfModelKind, kPpfModelFormatVersion);
  BinaryReader in(payload, path);
  PpfModel model;
  model.obj_id = in.I32();
  model.name = in.String();
  model.diameter_m = in.F64();
  model.extent_m = in.F64();
  model.sampling_m = in.F64();
  model.angle_bins = in.I32();
  if (!(model.diameter_m > 0 && model.diameter_m < 100) || !(model.extent_m > 0) ||
      !(model.sampling_m > 0.005 * model.diameter_m && model.sampling_m < model.diameter_m) ||
      model.angle_bins < 6 || model.angle_bins > 180 || model.angle_bins % 2)
    throw InputError(path, "corrupt: implausible diameter, sampling or angle bins");
  model.sample = ReadSurface(in);
  model.surface = ReadSurface(in);
  in.ExpectEnd();
  if (model.sample.size() < 3 || model.surface.empty())
    throw InputError(path, "corrupt: empty surface sample");
  return model;
}

struct PpfRecognizer::Impl {
  std::vector<PpfModel> models;
  PpfOptions options;
  std::vector<PairTable> tables;
  std::vector<VerifiedObject> objects;

  // The clustered votes of one model in one prepared frame (camera frame).
  std::vector<Vote> VoteFrame(std::size_t m, const ScenePoints& scene, PpfStats* stats) const;
};

PpfRecognizer::PpfRecognizer(std::vector<PpfModel> models, PpfOptions options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->models = std::move(models);
  impl_->options = std::move(options);
  impl_->tables.resize(impl_->models.size());
  ParallelFor(int(impl_->models.size()), impl_->options.threads, [&](int m) {
    impl_->tables[std::size_t(m)] = BuildTable(impl_->models[std::size_t(m)]);
  });
  for (const PpfModel& model : impl_->models)
    impl_->objects.push_back(
        {model.obj_id, &model.surface, PrincipalAxes(model.surface), model.extent_m});
}
PpfRecognizer::~PpfRecognizer() = default;
PpfRecognizer::PpfRecognizer(PpfRecognizer&&) noexcept = default;
PpfRecognizer& PpfRecognizer::operator=(PpfRecognizer&&) noexcept = default;
const std::vector<PpfModel>& PpfRecognizer::models() const { return impl_->models; }
const PpfOptions& PpfRecognizer::options() const { return impl_->options; }

std::vector<Vote> PpfRecognizer::Impl::VoteFrame(std::size_t m, const ScenePoints& scene,
                                                 PpfStats* stats) const {
  const PpfModel& model = models[m];
  const PairTable& table = tables[m];
  const SurfaceSample& sample = model.sample;
  const pcl::PointCloud<pcl::PointNormal>::Ptr cloud = SampleScene(scene, model.sampling_m);
  stats->scene_points += (long long)cloud->points.size();
  if (cloud->points.size() < 3) return {};
  pcl::KdTreeFLANN<pcl::PointNormal> tree;
  tree.setInputCloud(cloud);
  const int bins = model.angle_bins;
  const float angle_step = table.angle_step;
  std::vector<float> accumulator(sample.size() * std::size_t(bins), 0.0f);
  std::vector<std::uint32_t> touched;
  std::vector<int> neighbors;
  std::vector<float> distances;
  std::vector<Vote> votes;
  const auto position = [&](std::size_t i) {
    const pcl::PointNormal& p = cloud->points[i];
    return Eigen::Vector3f(p.x, p.y, p.z);
  };
  const auto normal = [&](std::size_t i) {
    const pcl::PointNormal& p = cloud->points[i];
    return Eigen::Vector3f(p.normal_x, p.normal_y, p.normal_z);
  };
  long long pair_count = 0, vote_count = 0;
  for (std::size_t r = 0; r < cloud->points.size(); r += std::size_t(options.reference_stride)) {
    const Eigen::Vector3f sr = position(r), nr = normal(r);
    const Eigen::Matrix3f scene_to_x = RotationToX(nr);
    tree.radiusSearch(cloud->points[r], model.diameter_m, neighbors, distances);
    for (std::uint32_t t : touched) accumulator[t] = 0;
    touched.clear();
    for (int j : neighbors) {
      if (std::size_t(j) == r) continue;
      Feature f;
      const Eigen::Vector3f sj = position(std::size_t(j));
      if (!Describe(sr, nr, sj, normal(std::size_t(j)), table.distance_step, angle_step, &f))
        continue;
      ++pair_count;
      const float alpha_s = AlphaOf(scene_to_x, sr, sj);
      // The bins to look up per dimension: its own and, near an edge, the neighbour.
      std::array<std::array<int, 2>, 4> choices;
      std::array<int, 4> choice_count;
      bool valid = true;
      for (int k = 0; k < 4; ++k) {
        const float value = f.bins[std::size_t(k)];
        const int limit = k == 0 ? table.distance_bins : table.angle_bins;
        const int q = std::min(int(value), limit - 1);
        if (k == 0 && int(value) >= limit) valid = false;
        choices[std::size_t(k)][0] = q;
        choice_count[std::size_t(k)] = 1;
        if (options.neighbor_bins) {
          const float frac = value - float(q);
          if (frac < 0.25f && q > 0)
            choices[std::size_t(k)][choice_count[std::size_t(k)]++] = q - 1;
          else if (frac > 0.75f && q + 1 < limit)
            choices[std::size_t(k)][choice_count[std::size_t(k)]++] = q + 1;
        }
      }
      if (!valid) continue;
      for (int a = 0; a < choice_count[0]; ++a)
        for (int b = 0; b < choice_count[1]; ++b)
          for (int c = 0; c < choice_count[2]; ++c)
            for (int d = 0; d < choice_count[3]; ++d) {
              const int key = table.Key({choices[0][std::size_t(a)], choices[1][std::size_t(b)],
                                         choices[2][std::size_t(c)], choices[3][std::size_t(d)]});
              const std::uint32_t begin = table.offsets[std::size_t(key)];
              const std::uint32_t end = table.offsets[std::size_t(key) + 1];
              if (begin == end) continue;
              const std::uint32_t size = end - begin;
              std::uint32_t stride = 1;
              if (options.max_pairs_per_key > 0 && size > std::uint32_t(options.max_pairs_per_key))
                stride = (size + std::uint32_t(options.max_pairs_per_key) - 1) /
                         std::uint32_t(options.max_pairs_per_key);
              const float weight = float(stride);
              // Each scene pair walks another residue class of a strided key.
              for (std::uint32_t e = begin + std::uint32_t(j) % stride; e < end; e += stride) {
                const PairTable::Entry& entry = table.entries[e];
                float alpha = alpha_s - entry.alpha;
                if (alpha < -kPi) alpha += 2 * kPi;
                if (alpha >= kPi) alpha -= 2 * kPi;
                const float position_in_bins = (alpha + kPi) / angle_step;
                const int bin = std::min(int(position_in_bins), bins - 1);
                const std::size_t base = std::size_t(entry.reference) * std::size_t(bins);
                const std::size_t index = base + std::size_t(bin);
                if (accumulator[index] == 0) touched.push_back(std::uint32_t(index));
                accumulator[index] += weight;
                ++vote_count;
                if (options.neighbor_alpha) {
                  const float frac = position_in_bins - float(bin);
                  const int other = frac < 0.5f ? (bin + bins - 1) % bins : (bin + 1) % bins;
                  const std::size_t index2 = base + std::size_t(other);
                  if (accumulator[index2] == 0) touched.push_back(std::uint32_t(index2));
                  accumulator[index2] += weight;
                }
              }
            }
    }
    float best = 0;
    std::uint32_t best_index = 0;
    for (std::uint32_t t : touched)
      if (accumulator[t] > best || (accumulator[t] == best && t < best_index)) {
        best = accumulator[t];
        best_index = t;
      }
    if (best <= 0) continue;
    const std::size_t reference = best_index / std::uint32_t(bins);
    const int bin = int(best_index % std::uint32_t(bins));
    const float alpha = -kPi + (float(bin) + 0.5f) * angle_step;
    votes.push_back({VotePose(scene_to_x, sr, table.rotation_to_x[reference],
                              sample.points_in_model[reference], alpha),
                     best});
  }
  stats->pairs += pair_count;
  stats->votes += vote_count;
  return ClusterVotes(std::move(votes), options.cluster_translation_fraction * model.diameter_m,
                      options.cluster_rotation_deg * std::numbers::pi / 180,
                      options.clusters_per_frame);
}

std::vector<Detection> PpfRecognizer::Recognize(std::span<const DepthView> views,
                                                PpfStats* stats) const {
  const auto start = std::chrono::steady_clock::now();
  const PpfOptions& options = impl_->options;
  const std::size_t models = impl_->models.size();
  PpfStats total;
  if (views.empty() || models == 0) {
    if (stats) *stats = total;
    return {};
  }
  const std::vector<DepthView> voting = SpreadViews(views, options.frames);
  const std::vector<DepthView> prescreen_views = SpreadViews(views, options.prescreen_views);

  std::vector<ScenePoints> scenes(voting.size());
  ParallelFor(int(voting.size()), options.threads, [&](int f) {
    scenes[std::size_t(f)] = PrepareScene(voting[std::size_t(f)], options);
  });
  total.preparation_s = SecondsSince(start);

  // One task per (model, frame); each writes its own slot.
  const std::size_t tasks = models * voting.size();
  std::vector<std::vector<Vote>> task_votes(tasks);
  std::vector<PpfStats> task_stats(tasks);
  std::vector<double> task_seconds(tasks, 0);
  ParallelFor(int(tasks), options.threads, [&](int t) {
    const auto task_start = std::chrono::steady_clock::now();
    const std::size_t m = std::size_t(t) / voting.size(), f = std::size_t(t) % voting.size();
    task_votes[std::size_t(t)] = impl_->VoteFrame(m, scenes[f], &task_stats[std::size_t(t)]);
    task_seconds[std::size_t(t)] = SecondsSince(task_start);
  });

  // Per model: its clusters of every voting frame, in the world frame, prescreened.
  std::vector<std::vector<std::size_t>> chosen(models);
  std::vector<std::vector<Pose>> poses(models);
  std::vector<double> prescreen_seconds(models, 0);
  ParallelFor(int(models), options.threads, [&](int mi) {
    const auto prescreen_start = std::chrono::steady_clock::now();
    const std::size_t m = std::size_t(mi);
    // An object cannot lie inside its support: a hypothesis whose centroid is beneath a support
    // plane found in any voting frame is dropped (a flat box sunk into the table has its top face
    // where the table is, and the table's depth would confirm it).
    const Eigen::Vector3d centroid_in_model = impl_->objects[m].axes.centroid_in_model;
    const auto beneath_support = [&](const Pose& world_from_model) {
      for (std::size_t g = 0; g < voting.size(); ++g) {
        if (!scenes[g].support_in_cam) continue;
        const Eigen::Vector4d& plane = *scenes[g].support_in_cam;
        const Eigen::Vector3d c = voting[g].cam_from_world * (world_from_model * centroid_in_model);
        if (plane.head<3>().dot(c) + plane(3) < 0) return true;
      }
      return false;
    };
    for (std::size_t f = 0; f < voting.size(); ++f) {
      const Pose world_from_cam = voting[f].cam_from_world.Inverse();
      for (const Vote& v : task_votes[m * voting.size() + f]) {
        const Pose world_from_model = world_from_cam * v.cam_from_model;
        if (!beneath_support(world_from_model)) poses[m].push_back(world_from_model);
      }
    }
    chosen[m] =
        PrescreenBest(impl_->objects[m], poses[m], prescreen_views, options.selection.prescreen,
                      options.verify_hypotheses, options.hypotheses_per_place);
    prescreen_seconds[m] = SecondsSince(prescreen_start);
  });
  std::vector<Hypothesis> hypotheses;
  for (std::size_t m = 0; m < models; ++m) {
    total.hypotheses += int(poses[m].size());
    for (std::size_t h : chosen[m]) hypotheses.push_back({int(m), poses[m][h]});
  }
  SelectionOptions selection = options.selection;
  selection.threads = options.threads;
  double verification_s = 0;
  std::vector<Detection> detections;
  for (SelectedDetection& s :
       VerifyAndSelect(impl_->objects, hypotheses, views, selection, &verification_s)) {
    const Hypothesis& h = hypotheses[s.hypothesis];
    Detection d;
    d.obj_id = impl_->models[std::size_t(h.object)].obj_id;
    d.world_from_model = s.verification.world_from_model;
    d.score = s.score;
    d.verified = true;
    d.verification = std::move(s.verification);
    detections.push_back(std::move(d));
  }
  for (std::size_t t = 0; t < tasks; ++t) {
    total.scene_points += task_stats[t].scene_points;
    total.pairs += task_stats[t].pairs;
    total.votes += task_stats[t].votes;
    total.voting_cpu_s += task_seconds[t];
  }
  total.verified = int(hypotheses.size());
  total.verification_cpu_s =
      verification_s + std::accumulate(prescreen_seconds.begin(), prescreen_seconds.end(), 0.0);
  total.seconds = SecondsSince(start);
  if (stats) *stats = total;
  return detections;
}

PpfSceneCloud PrepareSceneCloud(const DepthView& view, const PpfOptions& options) {
  options.Check();
  const ScenePoints scene = PrepareScene(view, options);
  PpfSceneCloud out;
  out.support_removed = scene.support_in_cam.has_value();
  for (const pcl::PointNormal& p : scene.cloud->points) {
    out.points_in_cam.emplace_back(p.x, p.y, p.z);
    out.normals_in_cam.emplace_back(p.normal_x, p.normal_y, p.normal_z);
  }
  return out;
}

std::vector<PpfModel> LoadPpfModels(const fs::path& models_dir) {
  std::error_code ec;
  if (!fs::is_directory(models_dir, ec))
    throw InputError(models_dir, "not a models folder (posebench train --out writes one)");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(models_dir, ec))
    if (entry.path().extension() == ".ppfmodel") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(models_dir, "no PPF models (*.ppfmodel) in the folder");
  std::vector<PpfModel> models;
  for (const fs::path& file : files) {
    models.push_back(LoadPpfModel(file));
    if (PpfModelPath(models_dir, models.back().obj_id) != file)
      throw InputError(file, "holds obj_id " + std::to_string(models.back().obj_id) +
                                 ", its name says otherwise");
  }
  return models;
}

namespace {

class PpfSession : public SceneSession {
 public:
  explicit PpfSession(const PpfRecognizer& recognizer) : recognizer_(recognizer) {}
  void AddFrame(const RgbdFrame& frame, const Pose& cam_from_world,
                FrameSeconds* seconds) override {
    views_.push_back({frame.depth_m, frame.color_bgr, frame.intrinsics, cam_from_world});
    if (seconds) *seconds = {};
  }
  std::vector<Detection> Recognize(RecognitionSeconds* seconds) override {
    PpfStats stats;
    std::vector<Detection> detections = recognizer_.Recognize(views_, &stats);
    if (seconds) *seconds = {stats.seconds, stats.voting_cpu_s, 0, stats.verification_cpu_s};
    return detections;
  }

 private:
  const PpfRecognizer& recognizer_;
  std::vector<DepthView> views_;
};

class PpfMethod : public Method {
 public:
  PpfMethod(std::vector<PpfModel> models, PpfOptions options)
      : recognizer_(std::move(models), std::move(options)) {}
  std::string name() const override { return "ppf"; }
  int model_count() const override { return int(recognizer_.models().size()); }
  std::unique_ptr<SceneSession> NewScene() const override {
    return std::make_unique<PpfSession>(recognizer_);
  }

 private:
  PpfRecognizer recognizer_;
};

}  // namespace

std::unique_ptr<Method> MakePpfMethod(std::vector<PpfModel> models, PpfOptions options) {
  return std::make_unique<PpfMethod>(std::move(models), std::move(options));
}

}  // namespace posebench::recognizer
