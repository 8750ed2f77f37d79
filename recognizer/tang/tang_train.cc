// Training of seed 002 (sec. III; tang.h): cloud, Poisson mesh, masked SIFT lifted onto the mesh,
// view hue histograms; and the model files.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>

#include <fcntl.h>
#include <unistd.h>
#include <numeric>
#include <string>

#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/surface/poisson.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/rgbd_frame.h"
#include "core/util.h"
#include "recognizer/features/support_plane.h"
#include "recognizer/model_files/binary_io.h"
#include "recognizer/tang/tang.h"

namespace posebench::recognizer {
namespace fs = std::filesystem;
namespace {

constexpr const char* kTangModelKind = "tang model";

// pcl::Poisson keeps its octree allocator and node data in static globals: one at a time.
std::mutex& PoissonMutex() {
  static std::mutex mutex;
  return mutex;
}

cv::Mat Gray(const cv::Mat& color_bgr) {
  cv::Mat gray;
  cv::cvtColor(color_bgr, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

// A view's points near the object, its support plane (found in the view) removed: model frame,
// with colour and, in the normal fields, the unit direction toward the camera that saw them.
void AddViewPoints(const TrainingView& view, const TangTrainOptions& o,
                   pcl::PointCloud<pcl::PointXYZRGBNormal>& cloud, Eigen::Vector3f* up_in_model) {
  const RgbdFrame& f = view.rgbd;
  const CameraIntrinsics& k = f.intrinsics;
  const Pose model_from_cam = view.cam_from_model.Inverse();
  const Eigen::Vector3d camera_in_model = model_from_cam.translation();
  std::vector<Eigen::Vector3f> in_cam;
  std::vector<cv::Vec3b> colors;
  for (int v = 0; v < k.height_px; v += o.stride_px) {
    const float* depth = f.depth_m.ptr<float>(v);
    const cv::Vec3b* color = f.color_bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < k.width_px; u += o.stride_px) {
      if (!HasDepth(depth[u])) continue;
      const Eigen::Vector3d p = k.Unproject(Eigen::Vector2d(u, v), depth[u]);
      if ((model_from_cam * p).norm() > o.crop_radius_m) continue;
      in_cam.push_back(p.cast<float>());
      colors.push_back(color[u]);
    }
  }
  if (in_cam.size() < 50) return;
  // The support: the dominant plane with both the camera and the model origin above it (a box's
  // top face has the origin below it: its points are set aside and the next plane tried).
  const Eigen::Vector3f origin_in_cam = view.cam_from_model.translation().cast<float>();
  std::optional<Eigen::Vector4f> plane;
  std::vector<Eigen::Vector3f> candidates = in_cam;
  for (int attempt = 0; attempt < 3 && !plane && candidates.size() >= 50; ++attempt) {
    const std::optional<Eigen::Vector4f> found = FitSupportPlane(candidates, o.plane_distance_m);
    if (!found) break;
    if (found->head<3>().dot(origin_in_cam) + (*found)[3] > 0) {
      plane = found;
      break;
    }
    std::vector<Eigen::Vector3f> rest;
    for (const Eigen::Vector3f& p : candidates)
      if (std::abs(found->head<3>().dot(p) + (*found)[3]) > o.plane_distance_m) rest.push_back(p);
    candidates = std::move(rest);
  }
  if (plane && up_in_model->isZero()) {
    // The support's normal, the camera on its positive side: up, in the model frame.
    *up_in_model =
        (model_from_cam.RotationMatrix() * plane->head<3>().cast<double>()).cast<float>();
  }
  for (std::size_t i = 0; i < in_cam.size(); ++i) {
    if (plane && plane->head<3>().dot(in_cam[i]) + (*plane)[3] <= o.plane_distance_m) continue;
    const Eigen::Vector3d p = model_from_cam * in_cam[i].cast<double>();
    const Eigen::Vector3d toward = (camera_in_model - p).normalized();
    pcl::PointXYZRGBNormal q;
    q.x = float(p.x());
    q.y = float(p.y());
    q.z = float(p.z());
    q.b = colors[i][0];
    q.g = colors[i][1];
    q.r = colors[i][2];
    q.normal_x = float(toward.x());
    q.normal_y = float(toward.y());
    q.normal_z = float(toward.z());
    cloud.push_back(q);
  }
}

// The largest Euclidean cluster of the voxelized cloud, with normals (PCL, 16 neighbours) turned
// toward the averaged direction of the cameras that saw each voxel.
pcl::PointCloud<pcl::PointXYZRGBNormal> ObjectCloud(
    const pcl::PointCloud<pcl::PointXYZRGBNormal>& merged, const TangTrainOptions& o) {
  pcl::PointCloud<pcl::PointXYZRGBNormal>::Ptr input(
      new pcl::PointCloud<pcl::PointXYZRGBNormal>(merged));
  pcl::PointCloud<pcl::PointXYZRGBNormal>::Ptr voxels(new pcl::PointCloud<pcl::PointXYZRGBNormal>);
  pcl::VoxelGrid<pcl::PointXYZRGBNormal> grid;
  grid.setInputCloud(input);
  grid.setLeafSize(float(o.voxel_m), float(o.voxel_m), float(o.voxel_m));
  grid.filter(*voxels);
  pcl::PointCloud<pcl::PointXYZRGBNormal> out;
  if (voxels->size() < 30) return out;
  pcl::search::KdTree<pcl::PointXYZRGBNormal>::Ptr tree(
      new pcl::search::KdTree<pcl::PointXYZRGBNormal>);
  tree->setInputCloud(voxels);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZRGBNormal> extraction;
  extraction.setClusterTolerance(o.cluster_tolerance_m);
  extraction.setMinClusterSize(30);
  extraction.setMaxClusterSize(std::numeric_limits<int>::max());
  extraction.setSearchMethod(tree);
  extraction.setInputCloud(voxels);
  extraction.extract(clusters);
  if (clusters.empty()) return out;
  // Largest; ties by the smallest first index (PCL sorts by size only).
  const auto largest = std::max_element(
      clusters.begin(), clusters.end(), [](const pcl::PointIndices& a, const pcl::PointIndices& b) {
        if (a.indices.size() != b.indices.size()) return a.indices.size() < b.indices.size();
        return *std::min_element(a.indices.begin(), a.indices.end()) >
               *std::min_element(b.indices.begin(), b.indices.end());
      });
  std::vector<int> indices = largest->indices;
  std::sort(indices.begin(), indices.end());
  for (int i : indices) out.push_back((*voxels)[std::size_t(i)]);
  // Normals from the cluster's own neighbourhoods.
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : out) xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> estimation;
  estimation.setInputCloud(xyz);
  estimation.setSearchMethod(
      pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  estimation.setKSearch(16);
  pcl::PointCloud<pcl::Normal> normals;
  estimation.compute(normals);
  for (std::size_t i = 0; i < out.size(); ++i) {
    Eigen::Vector3f n(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
    const Eigen::Vector3f toward(out[i].normal_x, out[i].normal_y, out[i].normal_z);
    if (!n.allFinite() || n.norm() < 0.5f) n = toward.normalized();
    if (n.dot(toward) < 0) n = -n;
    out[i].normal_x = n.x();
    out[i].normal_y = n.y();
    out[i].normal_z = n.z();
  }
  return out;
}

// Poisson's surface of the cloud, its triangles away from the data (the closed, unseen bottom and
// Poisson's overshoot) cut: model frame.
void PoissonMesh(const pcl::PointCloud<pcl::PointXYZRGBNormal>& cloud, const TangTrainOptions& o,
                 std::vector<Eigen::Vector3f>* vertices,
                 std::vector<std::array<std::uint32_t, 3>>* triangles) {
  pcl::PointCloud<pcl::PointNormal>::Ptr input(new pcl::PointCloud<pcl::PointNormal>);
  for (const auto& p : cloud) {
    pcl::PointNormal q;
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.normal_x = p.normal_x;
    q.normal_y = p.normal_y;
    q.normal_z = p.normal_z;
    input->push_back(q);
  }
  pcl::PointCloud<pcl::PointNormal> points;
  std::vector<pcl::Vertices> polygons;
  {
    const std::lock_guard<std::mutex> lock(PoissonMutex());
    // Its marching cubes printf a line for each edge it cannot pair ("Vertex pair not in
    // list"), on stdout, which is the CLI's: silenced while it runs (nothing else of ours prints
    // to stdout during training; the log comes after).
    std::fflush(stdout);
    const int saved_stdout = dup(STDOUT_FILENO);
    const int null_fd = open("/dev/null", O_WRONLY);
    if (saved_stdout >= 0 && null_fd >= 0) dup2(null_fd, STDOUT_FILENO);
    pcl::Poisson<pcl::PointNormal> poisson;
    poisson.setDepth(o.poisson_depth);
    poisson.setThreads(1);
    poisson.setInputCloud(input);
    poisson.reconstruct(points, polygons);
    std::fflush(stdout);
    if (saved_stdout >= 0 && null_fd >= 0) dup2(saved_stdout, STDOUT_FILENO);
    if (saved_stdout >= 0) close(saved_stdout);
    if (null_fd >= 0) close(null_fd);
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr data(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : cloud) data->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(data);
  std::vector<char> near(points.size(), 0);
  std::vector<int> index(1);
  std::vector<float> distance2(1);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const pcl::PointXYZ q(points[i].x, points[i].y, points[i].z);
    near[i] = tree.nearestKSearch(q, 1, index, distance2) == 1 &&
              distance2[0] <= float(o.trim_m * o.trim_m);
  }
  vertices->clear();
  triangles->clear();
  for (const auto& p : points) vertices->emplace_back(p.x, p.y, p.z);
  for (const pcl::Vertices& polygon : polygons) {
    if (polygon.vertices.size() != 3) continue;
    const std::array<std::uint32_t, 3> t{std::uint32_t(polygon.vertices[0]),
                                         std::uint32_t(polygon.vertices[1]),
                                         std::uint32_t(polygon.vertices[2])};
    if (t[0] >= points.size() || t[1] >= points.size() || t[2] >= points.size()) continue;
    if (near[t[0]] && near[t[1]] && near[t[2]]) triangles->push_back(t);
  }
}

}  // namespace

void TangTrainOptions::Check() const {
  if (geometry != "reconstructed" && geometry != "exact")
    throw InputError("--tang-geometry: must be reconstructed or exact, got '" + geometry + "'");
  if (stride_px < 1 || stride_px > 16) throw InputError("tang stride_px: must be in [1, 16]");
  if (!(crop_radius_m > 0) || !(voxel_m > 0) || !(plane_distance_m > 0) ||
      !(cluster_tolerance_m > 0) || !(trim_m > 0))
    throw InputError("tang training: distances must be positive");
  if (poisson_depth < 4 || poisson_depth > 10)
    throw InputError("tang poisson_depth: must be in [4, 10]");
  if (buffer_px < 0 || buffer_px > 100) throw InputError("tang buffer_px: must be in [0, 100]");
  views.Check();
}

TangModel TrainTangModel(int obj_id, std::string name, std::size_t view_count,
                         const std::function<TrainingView(std::size_t)>& view,
                         const Mesh* exact_mesh, const TangTrainOptions& o, TangTrainStats* stats) {
  o.Check();
  const bool exact = o.geometry == "exact";
  if (exact && exact_mesh == nullptr)
    throw InputError("tang: geometry exact needs the object's mesh");
  TangTrainStats local;
  TangTrainStats& s = stats ? *stats : local;
  s = {};
  TangModel model;
  model.obj_id = obj_id;
  model.name = std::move(name);
  model.geometry = o.geometry;

  // T1: the views' clouds merged in the model frame.
  const auto start = std::chrono::steady_clock::now();
  std::vector<TrainingView> views;
  views.reserve(view_count);
  pcl::PointCloud<pcl::PointXYZRGBNormal> merged;
  Eigen::Vector3f up = Eigen::Vector3f::Zero();
  for (std::size_t i = 0; i < view_count; ++i) {
    views.push_back(view(i));
    AddViewPoints(views.back(), o, merged, &up);
  }
  s.views = int(view_count);
  model.training_views = int(view_count);
  const pcl::PointCloud<pcl::PointXYZRGBNormal> cloud = ObjectCloud(merged, o);
  s.cloud_points = static_cast<long long>(cloud.size());
  if (cloud.size() < 100)
    throw InputError("tang: obj_id " + std::to_string(obj_id) + ": only " +
                     std::to_string(cloud.size()) +
                     " points of the object in its training views (is it within crop_radius_m "
                     "of the model origin?)");
  if (up.isZero()) up = Eigen::Vector3f::UnitZ();

  // T2: D, the Poisson mesh, or the dataset's mesh.
  if (exact) {
    model.mesh_vertices = exact_mesh->positions_m;
    model.mesh_triangles = exact_mesh->triangles;
  } else {
    PoissonMesh(cloud, o, &model.mesh_vertices, &model.mesh_triangles);
    if (model.mesh_triangles.empty())
      throw InputError("tang: obj_id " + std::to_string(obj_id) +
                       ": the Poisson reconstruction left no surface near the cloud");
  }
  // The bounding volume: of the cloud (a reconstruction's closed bottom is not the object), of
  // the mesh when exact.
  model.box_min = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  model.box_max = -model.box_min;
  std::vector<Eigen::Vector3f> box_points;
  if (exact) {
    box_points = model.mesh_vertices;
  } else {
    for (const auto& p : cloud) box_points.emplace_back(p.x, p.y, p.z);
  }
  for (const Eigen::Vector3f& p : box_points) {
    model.box_min = model.box_min.cwiseMin(p);
    model.box_max = model.box_max.cwiseMax(p);
  }
  model.diameter_m = PointSetDiameter(box_points);
  s.reconstruction_s = SecondsSince(start);

  // T3-T4: per view, SIFT inside D's silhouette (or the visible mask) plus the buffer; each
  // keypoint lifted onto D by its pixel's first hit.
  const auto features_start = std::chrono::steady_clock::now();
  const cv::Mat buffer = cv::getStructuringElement(
      cv::MORPH_ELLIPSE, cv::Size(2 * o.buffer_px + 1, 2 * o.buffer_px + 1));
  std::vector<cv::Mat> descriptor_rows;
  for (const TrainingView& v : views) {
    const CameraIntrinsics& k = v.rgbd.intrinsics;
    const cv::Mat d_depth =
        RasterizeDepth(model.mesh_vertices, model.mesh_triangles, k, v.cam_from_model);
    cv::Mat mask;
    if (exact) {
      if (v.mask.empty()) throw InputError("tang: geometry exact needs each view's visible mask");
      mask = v.mask > 0;
    } else {
      mask = d_depth > 0;
    }
    if (o.buffer_px > 0) cv::dilate(mask, mask, buffer);
    // SIFT on the whole view, masked: a crop would lose SIFT's coarsest octave (their count
    // follows the image size), whose keypoints the test frames have (measured: a crop to the
    // mask's box + 32 px cut single-frame recall in YCB clutter from 0.227 to 0.191).
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    DetectSift(Gray(v.rgbd.color_bgr), mask, o.sift, &keypoints, &descriptors);
    s.keypoints += static_cast<long long>(keypoints.size());
    const Pose model_from_cam = v.cam_from_model.Inverse();
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      const int u = int(std::lround(keypoints[i].pt.x)), w = int(std::lround(keypoints[i].pt.y));
      const float z = (u >= 0 && w >= 0 && u < k.width_px && w < k.height_px)
                          ? d_depth.at<float>(w, u)
                          : kNoDepth;
      if (!HasDepth(z)) {
        ++s.unlifted;
        continue;
      }
      const Eigen::Vector3d p =
          k.Unproject(Eigen::Vector2d(keypoints[i].pt.x, keypoints[i].pt.y), z);
      model.feature_points.push_back((model_from_cam * p).cast<float>());
      descriptor_rows.push_back(descriptors.row(int(i)));
    }
  }
  if (descriptor_rows.empty())
    throw InputError("tang: obj_id " + std::to_string(obj_id) +
                     ": no SIFT keypoint of its training views lies on the object");
  cv::vconcat(descriptor_rows, model.descriptors);
  for (int r = 0; r < model.descriptors.rows; ++r) {
    const double norm = cv::norm(model.descriptors.row(r));
    if (norm > 0) model.descriptors.row(r) *= 1 / norm;
  }
  s.features_s = SecondsSince(features_start);

  // T5: the hue histograms of the cloud from fn6's views.
  const auto histograms_start = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3f> points;
  std::vector<cv::Vec3b> colors;
  for (const auto& p : cloud) {
    points.emplace_back(p.x, p.y, p.z);
    colors.emplace_back(p.b, p.g, p.r);
  }
  model.view_histograms = ViewHistograms(points, colors, up, o.views);
  s.histograms_s = SecondsSince(histograms_start);
  return model;
}

// Descriptors are stored as bytes: a unit SIFT descriptor times 512 is what OpenCV computes (its
// values are saturated to whole numbers in [0, 255]), so the bytes lose at most rounding.
void SaveTangModel(const TangModel& m, const fs::path& path) {
  BinaryWriter out;
  out.I32(m.obj_id);
  out.String(m.name);
  out.String(m.geometry);
  out.F64(m.diameter_m);
  out.F32s(std::span<const float>(m.box_min.data(), 3));
  out.F32s(std::span<const float>(m.box_max.data(), 3));
  out.I32(m.training_views);
  out.U32(std::uint32_t(m.mesh_vertices.size()));
  for (const Eigen::Vector3f& v : m.mesh_vertices) out.F32s(std::span<const float>(v.data(), 3));
  out.U32(std::uint32_t(m.mesh_triangles.size()));
  for (const auto& t : m.mesh_triangles)
    for (std::uint32_t i : t) out.U32(i);
  out.U32(std::uint32_t(m.feature_points.size()));
  std::string bytes(kSiftDescriptorSize, '\0');
  for (std::size_t i = 0; i < m.feature_points.size(); ++i) {
    out.F32s(std::span<const float>(m.feature_points[i].data(), 3));
    const float* d = m.descriptors.ptr<float>(int(i));
    for (int j = 0; j < kSiftDescriptorSize; ++j)
      bytes[std::size_t(j)] = char(std::uint8_t(std::clamp(std::lround(d[j] * 512.0f), 0L, 255L)));
    out.String(bytes);
  }
  out.U32(std::uint32_t(m.view_histograms.size()));
  for (const HueHistogram& h : m.view_histograms) out.F32s(h);
  WriteBinaryFile(path, kTangModelKind, kTangModelFormatVersion, out.bytes());
}

TangModel LoadTangModel(const fs::path& path) {
  const std::string payload = ReadBinaryFile(path, kTangModelKind, kTangModelFormatVersion);
  BinaryReader in(payload, path);
  TangModel m;
  m.obj_id = in.I32();
  m.name = in.String();
  m.geometry = in.String();
  m.diameter_m = in.F64();
  in.F32s(std::span<float>(m.box_min.data(), 3));
  in.F32s(std::span<float>(m.box_max.data(), 3));
  m.training_views = in.I32();
  if (!(m.diameter_m > 0 && m.diameter_m < 100) ||
      !(m.box_min.array() <= m.box_max.array()).all() ||
      (m.geometry != "exact" && m.geometry != "reconstructed"))
    throw InputError(path, "corrupt: implausible diameter, box or geometry");
  const auto count = [&](std::size_t bytes_each, const char* what) {
    const std::uint32_t n = in.U32();
    if (std::size_t(n) * bytes_each > in.remaining())
      throw InputError(path, std::string("corrupt: more ") + what + " than the file holds");
    return n;
  };
  const std::uint32_t vertices = count(12, "vertices");
  m.mesh_vertices.resize(vertices);
  for (Eigen::Vector3f& v : m.mesh_vertices) in.F32s(std::span<float>(v.data(), 3));
  const std::uint32_t triangles = count(12, "triangles");
  m.mesh_triangles.resize(triangles);
  for (auto& t : m.mesh_triangles)
    for (std::uint32_t& i : t) {
      i = in.U32();
      if (i >= vertices) throw InputError(path, "corrupt: a triangle's vertex is out of range");
    }
  const std::uint32_t features = count(16 + kSiftDescriptorSize, "features");
  m.feature_points.resize(features);
  m.descriptors = cv::Mat(int(features), kSiftDescriptorSize, CV_32F);
  for (std::uint32_t i = 0; i < features; ++i) {
    in.F32s(std::span<float>(m.feature_points[i].data(), 3));
    float* d = m.descriptors.ptr<float>(int(i));
    const std::string bytes = in.String();
    if (bytes.size() != std::size_t(kSiftDescriptorSize))
      throw InputError(path, "corrupt: a descriptor of " + std::to_string(bytes.size()) + " bytes");
    for (int j = 0; j < kSiftDescriptorSize; ++j) d[j] = float(std::uint8_t(bytes[std::size_t(j)]));
    const double norm = cv::norm(m.descriptors.row(int(i)));
    if (!(norm > 0)) throw InputError(path, "corrupt: an empty descriptor");
    m.descriptors.row(int(i)) *= 1 / norm;
  }
  const std::uint32_t views = count(4 * kHueHistogramSize, "view histograms");
  m.view_histograms.resize(views);
  for (HueHistogram& h : m.view_histograms) in.F32s(h);
  in.ExpectEnd();
  if (m.feature_points.empty() || m.view_histograms.empty() || m.mesh_triangles.empty())
    throw InputError(path, "corrupt: no features, view histograms or mesh");
  // Positions within 100 diameters of the origin, histograms finite: a flipped bit in a float
  // must not reach the k-d trees or the z-buffer.
  const float reach = float(100 * m.diameter_m);
  const auto plausible = [&](const Eigen::Vector3f& p) {
    return p.allFinite() && p.cwiseAbs().maxCoeff() <= reach;
  };
  if (!plausible(m.box_min) || !plausible(m.box_max) ||
      !std::all_of(m.mesh_vertices.begin(), m.mesh_vertices.end(), plausible) ||
      !std::all_of(m.feature_points.begin(), m.feature_points.end(), plausible))
    throw InputError(path, "corrupt: a position that is not finite or lies far beyond the object");
  for (const HueHistogram& h : m.view_histograms)
    for (float value : h)
      if (!std::isfinite(value) || value < 0 || value > 1)
        throw InputError(path, "corrupt: a hue histogram value outside [0, 1]");
  return m;
}

fs::path TangModelPath(const fs::path& models_dir, int obj_id) {
  char name[32];
  std::snprintf(name, sizeof(name), "obj_%06d.tangmodel", obj_id);
  return models_dir / name;
}

std::vector<TangModel> LoadTangModels(const fs::path& models_dir) {
  std::error_code ec;
  if (!fs::is_directory(models_dir, ec))
    throw InputError(models_dir, "not a models folder (posebench train --out writes one)");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(models_dir, ec))
    if (entry.path().extension() == ".tangmodel") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(models_dir, "no tang models (*.tangmodel) in the folder");
  std::vector<TangModel> models;
  for (const fs::path& file : files) {
    models.push_back(LoadTangModel(file));
    if (TangModelPath(models_dir, models.back().obj_id) != file)
      throw InputError(file, "holds obj_id " + std::to_string(models.back().obj_id) +
                                 ", its name says otherwise");
  }
  return models;
}

}  // namespace posebench::recognizer
