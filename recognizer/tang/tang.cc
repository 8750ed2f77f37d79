// Recognition of seed 002 (sec. IV; tang.h): support planes and segments, SIFT and hue, NBNN,
// PnP RANSAC, consistency verification, undersegmentation recovery, scene consistency.
#include "recognizer/tang/tang.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <string>

#include <pcl/ModelCoefficients.h>
#include <pcl/console/print.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rgbd_frame.h"
#include "core/util.h"
#include "recognizer/vocabulary/vocabulary.h"  // ScopedOpenCvRng

namespace posebench::recognizer {
namespace {

// A frame's cloud: every stride-th pixel with depth in range, camera frame.
struct FrameCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<int> pixel;  // v * width + u
};

struct Plane {
  Eigen::Vector3f normal;  // unit, toward the camera
  float offset = 0;        // normal . x + offset = 0; > 0 at the camera
  std::vector<int> inliers;
};

struct Segment {
  std::vector<int> points;     // indices into the frame cloud, ascending
  std::vector<int> keypoints;  // indices into the frame's SIFT keypoints
  HueHistogram hue{};
};

struct TangHypothesis {
  int model = -1;
  Pose cam_from_model;
  int consistent = 0;
};

// The nearest model feature of every frame keypoint: index and squared distance.
struct Neighbours {
  std::vector<int> index;
  std::vector<float> distance2;
};

Pose PoseFromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat rotation;
  cv::Rodrigues(rvec, rotation);
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = rotation.at<double>(i, j);
  return Pose(r, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

cv::Mat CameraMatrix(const CameraIntrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}

std::array<Eigen::Vector3f, 8> BoxCorners(const TangModel& m, float margin) {
  std::array<Eigen::Vector3f, 8> corners;
  for (int i = 0; i < 8; ++i)
    corners[std::size_t(i)] =
        Eigen::Vector3f(i & 1 ? m.box_max.x() + margin : m.box_min.x() - margin,
                        i & 2 ? m.box_max.y() + margin : m.box_min.y() - margin,
                        i & 4 ? m.box_max.z() + margin : m.box_min.z() - margin);
  return corners;
}

bool InsideBox(const TangModel& m, const Eigen::Vector3f& p_in_model, float margin) {
  return (p_in_model.array() >= m.box_min.array() - margin).all() &&
         (p_in_model.array() <= m.box_max.array() + margin).all();
}

}  // namespace

void TangOptions::Check() const {
  if (stride_px < 1 || stride_px > 16) throw InputError("tang stride_px: must be in [1, 16]");
  if (!(min_depth_m > 0 && min_depth_m < max_depth_m))
    throw InputError("tang: need 0 < min_depth_m < max_depth_m");
  if (max_planes < 1 || !(min_plane_share > 0 && min_plane_share < 1) || !(plane_distance_m > 0) ||
      !(plane_merge >= 0) || min_points_above < 1 || !(cluster_tolerance_m > 0) ||
      min_segment_points < 3 || buffer_px < 0)
    throw InputError("tang: impossible segmentation settings");
  if (!(alpha >= 0) || top_labels < 1 || min_segment_features < 4 || flann_trees < 1 ||
      flann_checks < 1)
    throw InputError("tang: impossible NBNN settings");
  if (ransac_iterations < 1 || !(ransac_error_px > 0) ||
      !(ransac_confidence > 0 && ransac_confidence < 1) || min_inliers < 4)
    throw InputError("tang: impossible RANSAC settings");
  if (!(feature_gate > 0) || !(pose_gate_m > 0) || min_consistent < 1 || recovery_rounds < 0 ||
      !(box_margin_m >= 0) || !(min_occupancy >= 0 && min_occupancy <= 1))
    throw InputError("tang: impossible verification settings");
  if (threads < 0) throw InputError("tang threads: must be >= 0");
}

struct TangRecognizer::Impl {
  std::vector<TangModel> models;
  TangOptions options;
  std::vector<std::unique_ptr<cv::flann::Index>> indices;
  std::vector<pcl::KdTreeFLANN<pcl::PointXYZ>> positions;
  double max_diameter_m = 0;

  void Build() {
    indices.clear();
    positions.clear();
    positions.resize(models.size());
    for (std::size_t m = 0; m < models.size(); ++m) {
      const TangModel& model = models[m];
      // cv::flann's k-d forest draws from cv::theRNG(): seeded per object, so the trees and
      // hence the approximate neighbours are the same in every run and thread.
      const ScopedOpenCvRng rng(0x74616e67ULL + std::uint64_t(model.obj_id));
      if (options.exact_search)
        indices.push_back(
            std::make_unique<cv::flann::Index>(model.descriptors, cv::flann::LinearIndexParams()));
      else
        indices.push_back(std::make_unique<cv::flann::Index>(
            model.descriptors, cv::flann::KDTreeIndexParams(options.flann_trees)));
      pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
      for (const Eigen::Vector3f& p : model.feature_points)
        cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      positions[m].setInputCloud(cloud);
      max_diameter_m = std::max(max_diameter_m, model.diameter_m);
    }
  }

  FrameCloud Cloud(const DepthView& view) const {
    FrameCloud c;
    const CameraIntrinsics& k = view.intrinsics;
    for (int v = 0; v < k.height_px; v += options.stride_px) {
      const float* depth = view.depth_m.ptr<float>(v);
      for (int u = 0; u < k.width_px; u += options.stride_px) {
        const float z = depth[u];
        if (!HasDepth(z) || z < options.min_depth_m || z > options.max_depth_m) continue;
        c.points.push_back(k.Unproject(Eigen::Vector2d(u, v), z).cast<float>());
        c.pixel.push_back(v * k.width_px + u);
      }
    }
    return c;
  }

  // S1: RANSAC planes, one after another on what the earlier ones left (PCL's fixed seed:
  // deterministic); planes within eps_Plane of an earlier one are merged into it.
  std::vector<Plane> Planes(const FrameCloud& cloud) const {
    std::vector<Plane> planes;
    std::vector<int> remaining(cloud.points.size());
    std::iota(remaining.begin(), remaining.end(), 0);
    const std::size_t min_inliers = std::max<std::size_t>(
        3, std::size_t(options.min_plane_share * double(cloud.points.size())));
    for (int attempt = 0; attempt < options.max_planes && remaining.size() >= min_inliers;
         ++attempt) {
      pcl::PointCloud<pcl::PointXYZ>::Ptr points(new pcl::PointCloud<pcl::PointXYZ>);
      for (int i : remaining) {
        const Eigen::Vector3f& p = cloud.points[std::size_t(i)];
        points->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
      pcl::SACSegmentation<pcl::PointXYZ> sac;
      sac.setOptimizeCoefficients(true);
      sac.setModelType(pcl::SACMODEL_PLANE);
      sac.setMethodType(pcl::SAC_RANSAC);
      sac.setDistanceThreshold(options.plane_distance_m);
      sac.setMaxIterations(200);
      sac.setInputCloud(points);
      pcl::PointIndices inliers;
      pcl::ModelCoefficients coefficients;
      sac.segment(inliers, coefficients);
      if (inliers.indices.size() < min_inliers || coefficients.values.size() != 4) break;
      Plane plane;
      plane.normal =
          Eigen::Vector3f(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
      const float norm = plane.normal.norm();
      if (!(norm > 0)) break;
      plane.normal /= norm;
      plane.offset = coefficients.values[3] / norm;
      if (plane.offset < 0) {
        plane.normal = -plane.normal;
        plane.offset = -plane.offset;
      }
      std::vector<char> is_inlier(remaining.size(), 0);
      for (int i : inliers.indices) is_inlier[std::size_t(i)] = 1;
      std::vector<int> rest;
      for (std::size_t i = 0; i < remaining.size(); ++i)
        (is_inlier[i] ? plane.inliers : rest).push_back(remaining[i]);
      remaining = std::move(rest);
      bool merged = false;
      for (Plane& earlier : planes)
        if ((earlier.normal - plane.normal).norm() <= options.plane_merge &&
            std::abs(earlier.offset - plane.offset) <= options.plane_merge) {
          earlier.inliers.insert(earlier.inliers.end(), plane.inliers.begin(), plane.inliers.end());
          std::sort(earlier.inliers.begin(), earlier.inliers.end());
          merged = true;
          break;
        }
      if (!merged) planes.push_back(std::move(plane));
    }
    return planes;
  }

  // The points above a plane (between 1.5 inlier distances and 1.5 of the largest model
  // diameter over it) whose foot lies within the convex hull of the plane's inliers.
  std::vector<int> Above(const FrameCloud& cloud, const Plane& plane,
                         const std::vector<char>& removed) const {
    const Eigen::Vector3f e1 = plane.normal.unitOrthogonal(), e2 = plane.normal.cross(e1);
    std::vector<cv::Point2f> feet;
    for (int i : plane.inliers) {
      const Eigen::Vector3f& p = cloud.points[std::size_t(i)];
      feet.emplace_back(p.dot(e1), p.dot(e2));
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(feet, hull);
    std::vector<int> out;
    const float low = float(1.5 * options.plane_distance_m),
                high = float(1.5 * std::max(max_diameter_m, 0.05));
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      if (removed[i]) continue;
      const Eigen::Vector3f& p = cloud.points[i];
      const float h = plane.normal.dot(p) + plane.offset;
      if (h < low || h > high) continue;
      if (cv::pointPolygonTest(hull, cv::Point2f(p.dot(e1), p.dot(e2)), false) < 0) continue;
      out.push_back(int(i));
    }
    return out;
  }

  // Euclidean clusters of the given points (PCL), each sorted, in order of their first point.
  std::vector<std::vector<int>> Clusters(const FrameCloud& cloud,
                                         const std::vector<int>& ids) const {
    std::vector<std::vector<int>> out;
    if (ids.size() < std::size_t(options.min_segment_points)) return out;
    pcl::PointCloud<pcl::PointXYZ>::Ptr points(new pcl::PointCloud<pcl::PointXYZ>);
    for (int i : ids) {
      const Eigen::Vector3f& p = cloud.points[std::size_t(i)];
      points->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(points);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> extraction;
    extraction.setClusterTolerance(options.cluster_tolerance_m);
    extraction.setMinClusterSize(options.min_segment_points);
    extraction.setMaxClusterSize(std::numeric_limits<int>::max());
    extraction.setSearchMethod(tree);
    extraction.setInputCloud(points);
    std::vector<pcl::PointIndices> clusters;
    extraction.extract(clusters);
    for (const pcl::PointIndices& c : clusters) {
      std::vector<int> members;
      for (int i : c.indices) members.push_back(ids[std::size_t(i)]);
      std::sort(members.begin(), members.end());
      out.push_back(std::move(members));
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  // S2: the segment's keypoints (inside its pixels plus the buffer) and hue histogram.
  Segment Describe(std::vector<int> points, const FrameCloud& cloud, const DepthView& view,
                   const std::vector<cv::KeyPoint>& keypoints) const {
    Segment s;
    s.points = std::move(points);
    const CameraIntrinsics& k = view.intrinsics;
    cv::Mat mask(k.height_px, k.width_px, CV_8U, cv::Scalar(0));
    std::vector<cv::Vec3b> colors;
    for (int i : s.points) {
      const int pixel = cloud.pixel[std::size_t(i)];
      const int u = pixel % k.width_px, v = pixel / k.width_px;
      mask.at<std::uint8_t>(v, u) = 255;
      if (!view.color_bgr.empty()) colors.push_back(view.color_bgr.at<cv::Vec3b>(v, u));
    }
    const int radius = options.stride_px + options.buffer_px;
    cv::dilate(
        mask, mask,
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      const int u = int(std::lround(keypoints[i].pt.x)), v = int(std::lround(keypoints[i].pt.y));
      if (u >= 0 && v >= 0 && u < k.width_px && v < k.height_px && mask.at<std::uint8_t>(v, u))
        s.keypoints.push_back(int(i));
    }
    s.hue = ComputeHueHistogram(colors, HueOptions());
    return s;
  }

  // S4-S5 for one label: PnP RANSAC over the NN matches, LM on its inliers, then the consistent
  // matches at that pose and a last LM on them.
  TangHypothesis PoseAndVerify(int m, const Segment& segment, const Neighbours& nn,
                               const std::vector<cv::KeyPoint>& keypoints,
                               const cv::Mat& descriptors, const DepthView& view) const {
    TangHypothesis h;
    h.model = m;
    const TangModel& model = models[std::size_t(m)];
    std::vector<cv::Point3f> object;
    std::vector<cv::Point2f> image;
    for (int r : segment.keypoints) {
      const Eigen::Vector3f& z = model.feature_points[std::size_t(nn.index[std::size_t(r)])];
      object.emplace_back(z.x(), z.y(), z.z());
      image.push_back(keypoints[std::size_t(r)].pt);
    }
    if (int(object.size()) < options.min_inliers) return h;
    const cv::Mat camera = CameraMatrix(view.intrinsics);
    cv::Mat rvec, tvec;
    std::vector<int> inliers;
    try {
      if (!cv::solvePnPRansac(object, image, camera, cv::noArray(), rvec, tvec, false,
                              options.ransac_iterations, float(options.ransac_error_px),
                              options.ransac_confidence, inliers, cv::SOLVEPNP_EPNP))
        return h;
    } catch (const cv::Exception&) {
      return h;  // degenerate matches (e.g. all model points on one spot)
    }
    if (int(inliers.size()) < options.min_inliers) return h;
    std::vector<cv::Point3f> object_in;
    std::vector<cv::Point2f> image_in;
    for (int i : inliers) {
      object_in.push_back(object[std::size_t(i)]);
      image_in.push_back(image[std::size_t(i)]);
    }
    cv::solvePnPRefineLM(object_in, image_in, camera, cv::noArray(), rvec, tvec);
    Pose cam_from_model = PoseFromRvecTvec(rvec, tvec);
    if (!(cam_from_model.translation().z() > options.min_depth_m) ||
        !cam_from_model.translation().allFinite())
      return h;

    // S5: every segment keypoint lifted onto D at this pose; consistent where a model feature
    // lies within pose_gate_m of it with a descriptor within feature_gate.
    int x0 = view.intrinsics.width_px, y0 = view.intrinsics.height_px, x1 = 0, y1 = 0;
    for (int r : segment.keypoints) {
      x0 = std::min(x0, int(std::floor(keypoints[std::size_t(r)].pt.x)));
      y0 = std::min(y0, int(std::floor(keypoints[std::size_t(r)].pt.y)));
      x1 = std::max(x1, int(std::ceil(keypoints[std::size_t(r)].pt.x)) + 1);
      y1 = std::max(y1, int(std::ceil(keypoints[std::size_t(r)].pt.y)) + 1);
    }
    x0 = std::max(0, x0);
    y0 = std::max(0, y0);
    x1 = std::min(view.intrinsics.width_px, x1);
    y1 = std::min(view.intrinsics.height_px, y1);
    if (x1 <= x0 || y1 <= y0) return h;
    CameraIntrinsics roi = view.intrinsics;
    roi.cx -= x0;
    roi.cy -= y0;
    roi.width_px = x1 - x0;
    roi.height_px = y1 - y0;
    const cv::Mat d_depth =
        RasterizeDepth(model.mesh_vertices, model.mesh_triangles, roi, cam_from_model);
    const Pose model_from_cam = cam_from_model.Inverse();
    const float gate2 = float(options.pose_gate_m * options.pose_gate_m);
    std::vector<int> found;
    std::vector<float> found_distance2;
    std::vector<cv::Point3f> object_consistent;
    std::vector<cv::Point2f> image_consistent;
    for (int r : segment.keypoints) {
      const cv::Point2f& pt = keypoints[std::size_t(r)].pt;
      const int u = int(std::lround(pt.x)) - x0, v = int(std::lround(pt.y)) - y0;
      if (u < 0 || v < 0 || u >= roi.width_px || v >= roi.height_px) continue;
      const float z = d_depth.at<float>(v, u);
      if (!HasDepth(z)) continue;
      const Eigen::Vector3f p =
          (model_from_cam * view.intrinsics.Unproject(Eigen::Vector2d(pt.x, pt.y), z))
              .cast<float>();
      if (positions[std::size_t(m)].radiusSearch(pcl::PointXYZ(p.x(), p.y(), p.z()),
                                                 options.pose_gate_m, found, found_distance2) <= 0)
        continue;
      const float* f = descriptors.ptr<float>(r);
      int best = -1;
      float best_distance2 = float(options.feature_gate);
      for (std::size_t j = 0; j < found.size(); ++j) {
        if (found_distance2[j] > gate2) continue;
        const float* g = model.descriptors.ptr<float>(found[j]);
        float dot = 0;
        for (int c = 0; c < kSiftDescriptorSize; ++c) dot += f[c] * g[c];
        const float distance2 = 2 - 2 * dot;
        if (distance2 <= best_distance2 &&
            (best < 0 || distance2 < best_distance2 || found[j] < best)) {
          best = found[j];
          best_distance2 = distance2;
        }
      }
      if (best < 0) continue;
      const Eigen::Vector3f& z_model = model.feature_points[std::size_t(best)];
      object_consistent.emplace_back(z_model.x(), z_model.y(), z_model.z());
      image_consistent.push_back(pt);
    }
    h.consistent = int(object_consistent.size());
    if (h.consistent >= 4) {
      cv::solvePnPRefineLM(object_consistent, image_consistent, camera, cv::noArray(), rvec, tvec);
      const Pose refined = PoseFromRvecTvec(rvec, tvec);
      if (refined.translation().allFinite() && refined.translation().z() > options.min_depth_m)
        cam_from_model = refined;
    }
    h.cam_from_model = cam_from_model;
    return h;
  }

  // S3-S5 for a segment: the NBNN ranking, then the best consistent hypothesis of its top labels.
  std::optional<TangHypothesis> RecognizeSegment(const Segment& segment,
                                                 const std::vector<Neighbours>& nn,
                                                 const std::vector<cv::KeyPoint>& keypoints,
                                                 const cv::Mat& descriptors, const DepthView& view,
                                                 TangStats* stats) const {
    if (int(segment.keypoints.size()) < options.min_segment_features) return std::nullopt;
    std::vector<std::pair<double, int>> costs;
    for (std::size_t m = 0; m < models.size(); ++m) {
      float hue = std::numeric_limits<float>::infinity();
      for (const HueHistogram& h : models[m].view_histograms)
        hue = std::min(hue, SquaredDistance(segment.hue, h));
      double cost = options.alpha * hue;
      for (int r : segment.keypoints) cost += nn[m].distance2[std::size_t(r)];
      costs.emplace_back(cost, int(m));
    }
    std::sort(costs.begin(), costs.end());
    const int labels = std::min<int>(options.top_labels, int(costs.size()));
    std::vector<TangHypothesis> hypotheses(static_cast<std::size_t>(labels));
    ParallelFor(labels, options.threads, [&](int i) {
      hypotheses[std::size_t(i)] = PoseAndVerify(costs[std::size_t(i)].second, segment,
                                                 nn[std::size_t(costs[std::size_t(i)].second)],
                                                 keypoints, descriptors, view);
    });
    if (stats) stats->hypotheses += labels;
    std::optional<TangHypothesis> best;
    for (const TangHypothesis& h : hypotheses)
      if (h.consistent >= options.min_consistent && (!best || h.consistent > best->consistent))
        best = h;
    return best;
  }

  // fn10: the share of the box's projected outline (pixels at the stride) that the frame's cloud
  // occupies: points inside the box (plus the margin) or in front of it.
  double Occupancy(const TangHypothesis& h, const DepthView& view) const {
    const TangModel& model = models[std::size_t(h.model)];
    const CameraIntrinsics& k = view.intrinsics;
    std::vector<cv::Point> outline;
    float nearest = std::numeric_limits<float>::infinity();
    for (const Eigen::Vector3f& corner : BoxCorners(model, 0)) {
      const Eigen::Vector3d c = h.cam_from_model * corner.cast<double>();
      if (!(c.z() > 0.01)) return 0;
      nearest = std::min(nearest, float(c.z()));
      const Eigen::Vector2d p = k.Project(c);
      outline.emplace_back(int(std::lround(std::clamp(p.x(), -1e5, 1e5))),
                           int(std::lround(std::clamp(p.y(), -1e5, 1e5))));
    }
    std::vector<cv::Point> hull;
    cv::convexHull(outline, hull);
    cv::Mat area(k.height_px, k.width_px, CV_8U, cv::Scalar(0));
    cv::fillConvexPoly(area, hull, cv::Scalar(255));
    const Pose model_from_cam = h.cam_from_model.Inverse();
    const float margin = float(options.box_margin_m);
    long long inside = 0, occupied = 0;
    for (int v = 0; v < k.height_px; v += options.stride_px) {
      const std::uint8_t* in = area.ptr<std::uint8_t>(v);
      const float* depth = view.depth_m.ptr<float>(v);
      for (int u = 0; u < k.width_px; u += options.stride_px) {
        if (!in[u]) continue;
        ++inside;
        if (!HasDepth(depth[u])) continue;
        if (depth[u] < nearest - margin) {
          ++occupied;
          continue;
        }
        const Eigen::Vector3f p =
            (model_from_cam * k.Unproject(Eigen::Vector2d(u, v), depth[u])).cast<float>();
        occupied += InsideBox(model, p, margin);
      }
    }
    return inside > 0 ? double(occupied) / double(inside) : 0;
  }

  std::vector<TangHypothesis> RecognizeView(const DepthView& view, TangStats* stats) const {
    const auto features_start = std::chrono::steady_clock::now();
    const FrameCloud cloud = Cloud(view);
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    if (!view.color_bgr.empty()) {
      cv::Mat gray;
      cv::cvtColor(view.color_bgr, gray, cv::COLOR_BGR2GRAY);
      DetectSift(gray, cv::Mat(), options.sift, &keypoints, &descriptors);
      for (int r = 0; r < descriptors.rows; ++r) {
        const double norm = cv::norm(descriptors.row(r));
        if (norm > 0) descriptors.row(r) *= 1 / norm;
      }
    }
    std::vector<TangHypothesis> accepted;
    if (keypoints.empty() || cloud.points.empty()) return accepted;
    // Every keypoint's nearest feature of every model (the segments share them).
    std::vector<Neighbours> nn(models.size());
    ParallelFor(int(models.size()), options.threads, [&](int m) {
      cv::Mat index(descriptors.rows, 1, CV_32S), distance2(descriptors.rows, 1, CV_32F);
      indices[std::size_t(m)]->knnSearch(descriptors, index, distance2, 1,
                                         cv::flann::SearchParams(options.flann_checks));
      nn[std::size_t(m)].index.assign(index.begin<int>(), index.end<int>());
      nn[std::size_t(m)].distance2.assign(distance2.begin<float>(), distance2.end<float>());
    });
    const std::vector<Plane> planes = Planes(cloud);
    if (stats) {
      stats->features_s += SecondsSince(features_start);
      stats->planes += int(planes.size());
    }
    const auto posing_start = std::chrono::steady_clock::now();
    std::vector<char> removed(cloud.points.size(), 0);
    std::vector<std::vector<int>> seen;  // segments already tried
    for (int round = 0; round <= options.recovery_rounds; ++round) {
      std::vector<std::vector<int>> segments;
      for (const Plane& plane : planes) {
        const std::vector<int> above = Above(cloud, plane, removed);
        if (int(above.size()) <= options.min_points_above) continue;
        for (std::vector<int>& c : Clusters(cloud, above))
          if (std::find(seen.begin(), seen.end(), c) == seen.end() &&
              std::find(segments.begin(), segments.end(), c) == segments.end())
            segments.push_back(std::move(c));
      }
      if (segments.empty()) break;
      for (std::vector<int>& points : segments) {
        seen.push_back(points);
        if (stats) ++stats->segments;
        const Segment segment = Describe(std::move(points), cloud, view, keypoints);
        const std::optional<TangHypothesis> h =
            RecognizeSegment(segment, nn, keypoints, descriptors, view, stats);
        if (h) accepted.push_back(*h);
      }
      // S6: the points inside accepted objects' boxes leave; the rest is segmented again.
      for (const TangHypothesis& h : accepted) {
        const Pose model_from_cam = h.cam_from_model.Inverse();
        for (std::size_t i = 0; i < cloud.points.size(); ++i)
          if (!removed[i] &&
              InsideBox(models[std::size_t(h.model)],
                        (model_from_cam * cloud.points[i].cast<double>()).cast<float>(),
                        float(options.box_margin_m)))
            removed[i] = 1;
      }
    }
    // fn10: the box's outline must be occupied by the cloud.
    std::vector<TangHypothesis> kept;
    for (const TangHypothesis& h : accepted)
      if (Occupancy(h, view) >= options.min_occupancy) kept.push_back(h);
    if (stats) stats->posing_cpu_s += SecondsSince(posing_start);
    return kept;
  }
};

TangRecognizer::TangRecognizer(std::vector<TangModel> models, TangOptions options)
    : impl_(std::make_unique<Impl>()) {
  // PCL's RANSAC prints an error for every degenerate sample it draws (isSampleGood), which the
  // plane search of a cluttered frame meets as a matter of course: noise for our users.
  static std::once_flag quiet;
  std::call_once(quiet, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
  options.Check();
  if (models.empty()) throw InputError("tang: no models");
  impl_->models = std::move(models);
  impl_->options = options;
  impl_->Build();
}
TangRecognizer::~TangRecognizer() = default;
TangRecognizer::TangRecognizer(TangRecognizer&&) noexcept = default;
TangRecognizer& TangRecognizer::operator=(TangRecognizer&&) noexcept = default;
const std::vector<TangModel>& TangRecognizer::models() const { return impl_->models; }

std::vector<Detection> TangRecognizer::Recognize(std::span<const DepthView> views,
                                                 TangStats* stats) const {
  const auto start = std::chrono::steady_clock::now();
  TangStats local;
  TangStats& s = stats ? *stats : local;
  s = {};
  struct WorldHypothesis {
    int model;
    Pose world_from_model;
    int consistent;
    std::size_t view;
  };
  std::vector<WorldHypothesis> all;
  for (std::size_t v = 0; v < views.size(); ++v) {
    const DepthView& view = views[v];
    const Pose world_from_cam = view.cam_from_world.Inverse();
    for (const TangHypothesis& h : impl_->RecognizeView(view, &s))
      all.push_back({h.model, world_from_cam * h.cam_from_model, h.consistent, v});
  }
  // S7: same-label hypotheses whose boxes overlap (centers nearer than the box's largest side)
  // are one object: the one with the most consistent matches gives the pose. Over several views
  // (a fused scene; the paper is single frame) their matches add up, and an object needs the
  // agreement of two views: a wrong pose from one view's chance matches does not repeat in
  // another view, a right one does.
  std::stable_sort(all.begin(), all.end(), [](const WorldHypothesis& a, const WorldHypothesis& b) {
    return a.consistent > b.consistent;
  });
  struct Cluster {
    std::size_t best;
    int support = 0;
    std::vector<std::size_t> views;
  };
  std::vector<Cluster> clusters;
  const auto center_of = [&](const WorldHypothesis& h) {
    const TangModel& model = impl_->models[std::size_t(h.model)];
    return h.world_from_model * (0.5f * (model.box_min + model.box_max)).cast<double>();
  };
  for (std::size_t i = 0; i < all.size(); ++i) {
    const WorldHypothesis& h = all[i];
    const TangModel& model = impl_->models[std::size_t(h.model)];
    const double side = (model.box_max - model.box_min).maxCoeff();
    Cluster* joined = nullptr;
    for (Cluster& c : clusters)
      if (all[c.best].model == h.model && (center_of(all[c.best]) - center_of(h)).norm() < side) {
        joined = &c;
        break;
      }
    if (!joined) {
      clusters.push_back({i, 0, {}});
      joined = &clusters.back();
    }
    joined->support += h.consistent;
    if (std::find(joined->views.begin(), joined->views.end(), h.view) == joined->views.end())
      joined->views.push_back(h.view);
  }
  const std::size_t min_views = std::min<std::size_t>(2, views.size());
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const Cluster& a, const Cluster& b) { return a.support > b.support; });
  std::vector<Detection> detections;
  for (const Cluster& c : clusters) {
    if (c.views.size() < min_views) continue;
    Detection d;
    d.obj_id = impl_->models[std::size_t(all[c.best].model)].obj_id;
    d.world_from_model = all[c.best].world_from_model;
    d.score = c.support;
    detections.push_back(d);
  }
  s.accepted = int(detections.size());
  s.seconds = SecondsSince(start);
  return detections;
}

namespace {

class TangSession : public SceneSession {
 public:
  explicit TangSession(const TangRecognizer& recognizer) : recognizer_(recognizer) {}
  void AddFrame(const RgbdFrame& frame, const Pose& cam_from_world,
                FrameSeconds* seconds) override {
    views_.push_back({frame.depth_m, frame.color_bgr, frame.intrinsics, cam_from_world});
    if (seconds) *seconds = {};
  }
  std::vector<Detection> Recognize(RecognitionSeconds* seconds) override {
    TangStats stats;
    std::vector<Detection> detections = recognizer_.Recognize(views_, &stats);
    if (seconds) *seconds = {stats.seconds, stats.posing_cpu_s, 0, 0};
    return detections;
  }

 private:
  const TangRecognizer& recognizer_;
  std::vector<DepthView> views_;
};

class TangMethod : public Method {
 public:
  explicit TangMethod(TangRecognizer recognizer) : recognizer_(std::move(recognizer)) {}
  std::string name() const override { return "tang"; }
  int model_count() const override { return int(recognizer_.models().size()); }
  std::unique_ptr<SceneSession> NewScene() const override {
    return std::make_unique<TangSession>(recognizer_);
  }

 private:
  TangRecognizer recognizer_;
};

}  // namespace

std::unique_ptr<Method> MakeTangMethod(std::vector<TangModel> models, TangOptions options) {
  return std::make_unique<TangMethod>(TangRecognizer(std::move(models), options));
}

}  // namespace posebench::recognizer
