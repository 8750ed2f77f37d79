// Seed 003's training (recognizer/liu/liu.h): spheres of the views, the encoder, the database, the
// search radius; and the folder's files.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

#include <opencv2/flann.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "core/random.h"
#include "core/util.h"
#include "recognizer/liu/encoder_train.h"
#include "recognizer/liu/liu.h"
#include "recognizer/liu/liu_sampling.h"
#include "recognizer/model_files/binary_io.h"
#include "recognizer/vocabulary/vocabulary.h"  // ScopedOpenCvRng

namespace posebench::recognizer {
namespace fs = std::filesystem;

void LiuSampling::Check() const {
  if (!(radius_m > 0 && radius_m < 10))
    throw InputError("liu: the sphere radius must be in (0, 10) m");
  if (points_per_sphere < 1 || points_per_sphere > 4096)
    throw InputError("liu: points per sphere must be in 1..4096");
  if (candidate_stride_px < 1 || sphere_stride_px < 1)
    throw InputError("liu: pixel strides must be >= 1");
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
    throw InputError("liu: impossible depth range");
}

void LiuTrainOptions::Check() const {
  LiuEncoderConfig config;
  if (!LiuEncoderConfigNamed(this->config, &config))
    throw InputError("--liu-config: must be tiny, default or large, got '" + this->config + "'");
  if (!(radius_fraction > 0 && radius_fraction <= 4))
    throw InputError("--liu-radius-fraction: must be in (0, 4]");
  if (!(radius_m >= 0 && radius_m < 10)) throw InputError("liu radius: must be in [0, 10) m");
  if (points_per_sphere < 1 || points_per_sphere > 4096)
    throw InputError("liu: points per sphere must be in 1..4096");
  if (candidate_stride_px < 1 || sphere_stride_px < 1)
    throw InputError("liu: pixel strides must be >= 1");
  if (keypoints_per_view < 1) throw InputError("liu: keypoints per view must be >= 1");
  if (max_views < 1) throw InputError("--liu-views: must be >= 1");
  if (inplane_turns < 1 || inplane_turns > 36) throw InputError("--liu-inplane: must be in 1..36");
  if (train_spheres_per_object < 1) throw InputError("liu: training spheres must be >= 1");
  if (epochs < 0 || epochs > 1000) throw InputError("--liu-epochs: must be in 0..1000");
  if (batch < 1) throw InputError("liu: batch must be >= 1");
  if (!(learning_rate > 0)) throw InputError("liu: learning rate must be > 0");
  if (!(radius_quantile > 0 && radius_quantile <= 1))
    throw InputError("liu: the search radius quantile must be in (0, 1]");
  if (threads < 0) throw InputError("liu threads: must be >= 0");
}

LiuViewSpheres CutViewSpheres(const OrganizedCloud& cloud, const cv::Mat& color_bgr,
                              const CameraIntrinsics& intrinsics, const cv::Mat& keep,
                              const LiuSampling& sampling, int keypoints,
                              const std::string& keypoint_sampling, bool fill, std::uint64_t seed) {
  LiuViewSpheres out;
  const std::vector<int> candidates = KeypointCandidates(cloud, keep, sampling.candidate_stride_px);
  if (candidates.empty()) return out;
  std::vector<int> chosen;
  if (keypoint_sampling == "random") {
    chosen = RandomSample(int(candidates.size()), keypoints, seed);
  } else {
    std::vector<Eigen::Vector3f> points;
    points.reserve(candidates.size());
    for (const int c : candidates) points.push_back(cloud.points[std::size_t(c)]);
    chosen = FarthestPointSample(points, keypoints);
  }
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    const int center = candidates[std::size_t(chosen[k])];
    const std::vector<int> pixels =
        GroupSphere(cloud, intrinsics, keep, center, sampling.radius_m, sampling.sphere_stride_px);
    const std::size_t begin = out.features.size();
    const int count = AppendSphereFeatures(cloud, color_bgr, pixels, center, sampling.radius_m,
                                           sampling.points_per_sphere, fill,
                                           DeriveSeed(seed, 0x5e4eULL, k), &out.features);
    const Eigen::Vector3f s = cloud.points[std::size_t(center)];
    // The ray frame: the ray through the keypoint turned onto the optical axis (the shortest
    // turn), so a sphere off the image center looks as it would at the center.
    const Eigen::Quaternionf ray_from_cam =
        Eigen::Quaternionf::FromTwoVectors(s.normalized(), Eigen::Vector3f::UnitZ());
    RotateSphereFeatures(std::span<float>(out.features).subspan(begin),
                         ray_from_cam.toRotationMatrix());
    out.keypoints.push_back(center);
    out.counts.push_back(count);
    out.ray_from_cam.push_back(ray_from_cam);
    out.keypoints_in_cam.push_back(s);
  }
  return out;
}

namespace {

constexpr char kLiuModelKind[] = "liu model";
constexpr char kLiuEncoderFileName[] = "liu_encoder.pbliu";
constexpr char kLiuEncoderKind[] = "liu encoder";

// `keep` of [0, size) spread evenly (all when fewer), and the others.
void SpreadIndices(std::size_t size, int keep, std::vector<std::size_t>* chosen,
                   std::vector<std::size_t>* others) {
  std::vector<char> taken(size, 0);
  if (size <= std::size_t(keep)) {
    std::fill(taken.begin(), taken.end(), 1);
  } else {
    for (int i = 0; i < keep; ++i) taken[std::size_t(double(i) * double(size) / keep)] = 1;
  }
  for (std::size_t i = 0; i < size; ++i) (taken[i] ? chosen : others)->push_back(i);
}

// The spheres of one object's views, with their annotations.
struct ObjectSpheres {
  std::vector<float> features;
  std::vector<std::size_t> begin;  // per sphere, into features
  std::vector<int> counts;
  std::vector<Eigen::Quaternionf> ray_from_model;
  std::vector<Eigen::Vector3f> center_offset_in_ray;
  std::vector<std::size_t> view;  // per sphere, the index of its view
  void Append(const LiuViewSpheres& v, std::size_t view_index, const Pose& cam_from_model,
              const Eigen::Vector3f& center_in_model) {
    const Eigen::Quaternionf cam_from_model_q(cam_from_model.RotationMatrix().cast<float>());
    const Eigen::Vector3f center_in_cam =
        (cam_from_model * center_in_model.cast<double>()).cast<float>();
    std::size_t offset = features.size();
    for (std::size_t k = 0; k < v.keypoints.size(); ++k) {
      begin.push_back(offset);
      counts.push_back(v.counts[k]);
      view.push_back(view_index);
      offset += std::size_t(v.counts[k]) * kLiuPointFeatures;
      ray_from_model.push_back((v.ray_from_cam[k] * cam_from_model_q).normalized());
      center_offset_in_ray.push_back(v.ray_from_cam[k] * (center_in_cam - v.keypoints_in_cam[k]));
    }
    features.insert(features.end(), v.features.begin(), v.features.end());
  }
  std::span<const float> Sphere(std::size_t i) const {
    return std::span<const float>(features).subspan(begin[i],
                                                    std::size_t(counts[i]) * kLiuPointFeatures);
  }
};

ObjectSpheres ViewSpheres(const LiuTrainObject& object, std::span<const std::size_t> views,
                          const LiuSampling& sampling, int keypoints,
                          const Eigen::Vector3f& center_in_model, std::uint64_t seed, int threads) {
  std::vector<LiuViewSpheres> per_view(views.size());
  std::vector<Pose> poses(views.size());
  ParallelFor(int(views.size()), threads, [&](int i) {
    const TrainingView view = object.view(views[std::size_t(i)]);
    const OrganizedCloud cloud = ComputeOrganizedCloud(view.rgbd.depth_m, view.rgbd.intrinsics,
                                                       sampling.min_depth_m, sampling.max_depth_m);
    per_view[std::size_t(i)] = CutViewSpheres(
        cloud, view.rgbd.color_bgr, view.rgbd.intrinsics, view.mask, sampling, keypoints, "fps",
        false, DeriveSeed(seed, std::uint64_t(object.obj_id), views[std::size_t(i)]));
    poses[std::size_t(i)] = view.cam_from_model;
  });
  ObjectSpheres out;
  for (std::size_t i = 0; i < views.size(); ++i)
    out.Append(per_view[i], views[i], poses[i], center_in_model);
  return out;
}

// A sphere filled to n points by repeated random sampling (its points once, then drawn again).
void AppendFilled(std::span<const float> sphere, int n, std::uint64_t seed,
                  std::vector<float>* out) {
  const int m = int(sphere.size() / kLiuPointFeatures);
  out->insert(out->end(), sphere.begin(), sphere.begin() + std::min(m, n) * kLiuPointFeatures);
  std::mt19937_64 rng(seed);
  for (int i = m; i < n; ++i) {
    const int j = UniformInt(rng, 0, m - 1);
    out->insert(out->end(), sphere.begin() + j * kLiuPointFeatures,
                sphere.begin() + (j + 1) * kLiuPointFeatures);
  }
}

double Quantile(std::vector<float> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const std::size_t i =
      std::min(values.size() - 1, std::size_t(std::ceil(q * double(values.size()))) - 1);
  return values[i];
}

}  // namespace

LiuModelSet TrainLiuModels(std::span<const LiuTrainObject> objects, const LiuTrainOptions& options,
                           LiuTrainStats* stats) {
  options.Check();
  if (objects.empty()) throw InputError("liu: no objects to train");
  LiuTrainStats local;
  LiuTrainStats& st = stats ? *stats : local;
  LiuModelSet set;
  LiuEncoderConfig config;
  LiuEncoderConfigNamed(options.config, &config);

  // One radius for the folder (one encoder): the fraction of the median shortest box edge.
  std::vector<double> edges;
  for (const LiuTrainObject& o : objects) {
    POSEBENCH_CHECK(o.mesh != nullptr && o.view);
    edges.push_back(double(o.mesh->BoundingBox().sizes().minCoeff()));
  }
  std::sort(edges.begin(), edges.end());
  const double median_edge = edges.size() % 2
                                 ? edges[edges.size() / 2]
                                 : 0.5 * (edges[edges.size() / 2 - 1] + edges[edges.size() / 2]);
  set.sampling.radius_m =
      float(options.radius_m > 0 ? options.radius_m : options.radius_fraction * median_edge);
  set.sampling.points_per_sphere = options.points_per_sphere;
  set.sampling.candidate_stride_px = options.candidate_stride_px;
  set.sampling.sphere_stride_px = options.sphere_stride_px;
  set.sampling.Check();

  // The spheres of every object's database views and of its held-out views.
  const auto spheres_start = std::chrono::steady_clock::now();
  std::vector<ObjectSpheres> database(objects.size()), held_out(objects.size());
  std::vector<char> held_out_from_database(objects.size(), 0);
  for (std::size_t o = 0; o < objects.size(); ++o) {
    const LiuTrainObject& object = objects[o];
    LiuObject model;
    model.obj_id = object.obj_id;
    model.name = object.name;
    model.diameter_m = object.mesh->DiameterM();
    const Eigen::AlignedBox3f box = object.mesh->BoundingBox();
    model.extent_m = double(box.sizes().maxCoeff());
    model.center_in_model = box.center();
    model.surface = SampleSurface(*object.mesh, DefaultSurfaceSpacingM(model.diameter_m));
    std::vector<std::size_t> chosen, others;
    SpreadIndices(object.view_count, options.max_views, &chosen, &others);
    if (chosen.empty())
      throw InputError("liu: no training views of obj_id " + std::to_string(object.obj_id));
    model.views = int(chosen.size());
    database[o] = ViewSpheres(object, chosen, set.sampling, options.keypoints_per_view,
                              model.center_in_model, options.seed, options.threads);
    if (database[o].counts.empty())
      throw InputError("liu: obj_id " + std::to_string(object.obj_id) +
                       " has no depth inside its masks in any training view");
    // Held out for the search radius: up to 8 of the other views, spread evenly; when every view
    // is in the database, 8 of them, each searched without its own view's entries.
    held_out_from_database[o] = others.empty();
    const std::vector<std::size_t>& pool = others.empty() ? chosen : others;
    std::vector<std::size_t> held, unused;
    SpreadIndices(pool.size(), 8, &held, &unused);
    for (std::size_t& h : held) h = pool[h];
    held_out[o] = ViewSpheres(object, held, set.sampling, 64, model.center_in_model,
                              options.seed + 1, options.threads);
    set.objects.push_back(std::move(model));
  }
  st.spheres_s = SecondsSince(spheres_start);

  // The encoder, on spheres of every object filled to n points.
  const auto training_start = std::chrono::steady_clock::now();
  std::vector<float> training;
  for (std::size_t o = 0; o < objects.size(); ++o) {
    const int count = int(database[o].counts.size());
    for (const int i : RandomSample(count, options.train_spheres_per_object,
                                    DeriveSeed(options.seed, 0x7a1eULL, o))) {
      AppendFilled(database[o].Sphere(std::size_t(i)), options.points_per_sphere,
                   DeriveSeed(options.seed, o, std::uint64_t(i)), &training);
      ++st.training_spheres;
    }
  }
  LiuEncoderTrainOptions train;
  train.epochs = options.epochs;
  train.batch = options.batch;
  train.learning_rate = options.learning_rate;
  train.seed = options.seed;
  LiuEncoderTrainResult trained =
      TrainLiuEncoder(config, training, options.points_per_sphere, train);
  st.initial_loss = trained.initial_loss;
  st.final_loss = trained.final_loss;
  st.epoch_loss = trained.epoch_loss;
  set.encoder = std::move(trained.encoder);
  st.training_s = SecondsSince(training_start);

  // The database: every sphere's descriptor, turned copies for the in-plane turns.
  const auto database_start = std::chrono::steady_clock::now();
  const LiuNetwork network(set.encoder);
  const int d = config.descriptor;
  for (std::size_t o = 0; o < objects.size(); ++o) {
    LiuObject& model = set.objects[o];
    const ObjectSpheres& s = database[o];
    const std::size_t spheres = s.counts.size();
    const std::size_t entries = spheres * std::size_t(options.inplane_turns);
    model.descriptors = cv::Mat(int(entries), d, CV_32F);
    model.ray_from_model.resize(entries);
    model.center_offset_in_ray.resize(entries);
    ParallelFor(int(spheres), options.threads, [&](int i) {
      std::vector<float> turned;
      for (int t = 0; t < options.inplane_turns; ++t) {
        const std::size_t e = std::size_t(i) * std::size_t(options.inplane_turns) + std::size_t(t);
        const Eigen::AngleAxisf turn(float(2 * std::numbers::pi * t / options.inplane_turns),
                                     Eigen::Vector3f::UnitZ());
        const std::span<const float> sphere = s.Sphere(std::size_t(i));
        turned.assign(sphere.begin(), sphere.end());
        if (t > 0) RotateSphereFeatures(turned, turn.toRotationMatrix());
        network.Describe(turned, s.counts[std::size_t(i)],
                         std::span<float>(model.descriptors.ptr<float>(int(e)), std::size_t(d)));
        model.ray_from_model[e] =
            (Eigen::Quaternionf(turn) * s.ray_from_model[std::size_t(i)]).normalized();
        model.center_offset_in_ray[e] = turn * s.center_offset_in_ray[std::size_t(i)];
      }
    });
    st.entries += (long long)entries;

    // R_o: the nearest entry of held-out spheres, its distance's quantile.
    const ObjectSpheres& h = held_out[o];
    if (h.counts.empty()) continue;
    cv::Mat queries(int(h.counts.size()), d, CV_32F);
    for (std::size_t i = 0; i < h.counts.size(); ++i)
      network.Describe(h.Sphere(i), h.counts[i],
                       std::span<float>(queries.ptr<float>(int(i)), std::size_t(d)));
    const ScopedOpenCvRng rng(DeriveSeed(options.seed, 0x11a0ULL, std::uint64_t(model.obj_id)));
    cv::flann::Index index(model.descriptors, cv::flann::KDTreeIndexParams(4));
    // The nearest entry of another view (a held-out view has none of its own in the database;
    // a database view's own entries are skipped among 64).
    const bool own_views = held_out_from_database[o];
    const int k = std::min(own_views ? 64 : 1, model.descriptors.rows);
    cv::Mat nearest(queries.rows, k, CV_32S), distance2(queries.rows, k, CV_32F);
    index.knnSearch(queries, nearest, distance2, k, cv::flann::SearchParams(128));
    std::vector<float> distances;
    for (int i = 0; i < queries.rows; ++i)
      for (int j = 0; j < k; ++j) {
        const int e = nearest.at<int>(i, j);
        if (e < 0 || e >= model.descriptors.rows) continue;
        if (s.view[std::size_t(e) / std::size_t(options.inplane_turns)] == h.view[std::size_t(i)])
          continue;
        distances.push_back(std::sqrt(std::max(0.0f, distance2.at<float>(i, j))));
        break;
      }
    model.search_radius = float(Quantile(distances, options.radius_quantile));
  }
  st.database_s = SecondsSince(database_start);
  return set;
}

fs::path LiuModelPath(const fs::path& models_dir, int obj_id) {
  char name[32];
  std::snprintf(name, sizeof(name), "obj_%06d.liumodel", obj_id);
  return models_dir / name;
}

void SaveLiuModels(const LiuModelSet& set, const fs::path& models_dir) {
  // The encoder file also holds the sampling: both are the folder's, trained together.
  {
    BinaryWriter out;
    out.F32(set.sampling.radius_m);
    out.I32(set.sampling.points_per_sphere);
    out.I32(set.sampling.candidate_stride_px);
    out.I32(set.sampling.sphere_stride_px);
    out.F64(set.sampling.min_depth_m);
    out.F64(set.sampling.max_depth_m);
    WriteLiuEncoder(set.encoder, out);
    WriteBinaryFile(models_dir / kLiuEncoderFileName, kLiuEncoderKind, kLiuModelFormatVersion,
                    out.bytes());
  }
  for (const LiuObject& m : set.objects) {
    BinaryWriter out;
    out.I32(m.obj_id);
    out.String(m.name);
    out.F64(m.diameter_m);
    out.F64(m.extent_m);
    for (int k = 0; k < 3; ++k) out.F32(m.center_in_model[k]);
    WriteSurface(m.surface, out);
    out.I32(m.views);
    out.F32(m.search_radius);
    out.U32(std::uint32_t(m.descriptors.rows));
    out.U32(std::uint32_t(m.descriptors.cols));
    POSEBENCH_CHECK(m.descriptors.isContinuous());
    out.F32s(
        std::span<const float>(m.descriptors.ptr<float>(), std::size_t(m.descriptors.total())));
    for (std::size_t e = 0; e < m.ray_from_model.size(); ++e) {
      const Eigen::Quaternionf& q = m.ray_from_model[e];
      for (const float v : {q.w(), q.x(), q.y(), q.z()}) out.F32(v);
      for (int k = 0; k < 3; ++k) out.F32(m.center_offset_in_ray[e][k]);
    }
    WriteBinaryFile(LiuModelPath(models_dir, m.obj_id), kLiuModelKind, kLiuModelFormatVersion,
                    out.bytes());
  }
}

namespace {

LiuObject LoadLiuObject(const fs::path& path, int descriptor_size) {
  const std::string payload = ReadBinaryFile(path, kLiuModelKind, kLiuModelFormatVersion);
  BinaryReader in(payload, path);
  LiuObject m;
  m.obj_id = in.I32();
  m.name = in.String();
  m.diameter_m = in.F64();
  m.extent_m = in.F64();
  for (int k = 0; k < 3; ++k) m.center_in_model[k] = in.F32();
  if (m.obj_id <= 0 || !(m.diameter_m > 0 && m.diameter_m < 100) ||
      !(m.extent_m > 0 && m.extent_m < 100) || !m.center_in_model.allFinite())
    throw InputError(path, "corrupt: implausible object size or id");
  m.surface = ReadSurface(in);
  m.views = in.I32();
  m.search_radius = in.F32();
  const std::uint32_t rows = in.U32(), cols = in.U32();
  if (int(cols) != descriptor_size)
    throw InputError(path, "corrupt: descriptors of " + std::to_string(cols) +
                               " values, the folder's encoder gives " +
                               std::to_string(descriptor_size));
  // Each entry takes (cols + 7) x 4 bytes: a count the file cannot hold is corrupt.
  if (std::uint64_t(rows) * (std::uint64_t(cols) + 7) * 4 > in.remaining())
    throw InputError(path, "truncated: " + std::to_string(rows) + " entries do not fit the file");
  if (rows == 0) throw InputError(path, "corrupt: no database entries");
  m.descriptors = cv::Mat(int(rows), int(cols), CV_32F);
  in.F32s(std::span<float>(m.descriptors.ptr<float>(), std::size_t(m.descriptors.total())));
  m.ray_from_model.resize(rows);
  m.center_offset_in_ray.resize(rows);
  for (std::uint32_t e = 0; e < rows; ++e) {
    const float w = in.F32(), x = in.F32(), y = in.F32(), z = in.F32();
    m.ray_from_model[e] = Eigen::Quaternionf(w, x, y, z);
    for (int k = 0; k < 3; ++k) m.center_offset_in_ray[e][k] = in.F32();
    if (!(std::abs(m.ray_from_model[e].norm() - 1.0f) < 1e-3f) ||
        !m.center_offset_in_ray[e].allFinite())
      throw InputError(path, "corrupt: entry " + std::to_string(e) + " has no valid pose");
  }
  in.ExpectEnd();
  if (!std::isfinite(m.search_radius) || m.search_radius < 0 || !cv::checkRange(m.descriptors))
    throw InputError(path, "corrupt: a descriptor or the search radius is not finite");
  return m;
}

}  // namespace

LiuModelSet LoadLiuModels(const fs::path& models_dir) {
  std::error_code ec;
  if (!fs::is_directory(models_dir, ec))
    throw InputError(models_dir, "not a models folder (posebench train --out writes one)");
  LiuModelSet set;
  const fs::path encoder_path = models_dir / kLiuEncoderFileName;
  if (!fs::exists(encoder_path, ec))
    throw InputError(encoder_path, "missing: a liu models folder holds its encoder here");
  {
    const std::string payload =
        ReadBinaryFile(encoder_path, kLiuEncoderKind, kLiuModelFormatVersion);
    BinaryReader in(payload, encoder_path);
    set.sampling.radius_m = in.F32();
    set.sampling.points_per_sphere = in.I32();
    set.sampling.candidate_stride_px = in.I32();
    set.sampling.sphere_stride_px = in.I32();
    set.sampling.min_depth_m = in.F64();
    set.sampling.max_depth_m = in.F64();
    try {
      set.sampling.Check();
    } catch (const InputError& e) {
      throw InputError(encoder_path, std::string("corrupt: ") + e.what());
    }
    set.encoder = ReadLiuEncoder(in);
    in.ExpectEnd();
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(models_dir, ec))
    if (entry.path().extension() == ".liumodel") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(models_dir, "no liu models (*.liumodel) in the folder");
  for (const fs::path& file : files) {
    set.objects.push_back(LoadLiuObject(file, set.encoder.config.descriptor));
    if (LiuModelPath(models_dir, set.objects.back().obj_id) != file)
      throw InputError(file, "holds obj_id " + std::to_string(set.objects.back().obj_id) +
                                 ", its name says otherwise");
  }
  return set;
}

}  // namespace posebench::recognizer
