#include "recognizer/features/shape_keypoints.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <optional>
#include <string>

#include <pcl/console/print.h>
#include <pcl/features/shot_lrf.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/util.h"
#include "recognizer/features/support_plane.h"

namespace posebench::recognizer {
namespace {

constexpr int kStride = 2;  // every 2nd pixel: the voxel grid is coarser than the pixels anyway

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// Principal curvatures (k1 >= k2) of the quadric c = A a^2 + B ab + C b^2 + D a + E b + F fitted
// to the neighbours (a, b, c) = R^T (q - p) of p in the keypoint frame R (z toward the camera).
// Nullopt for fewer than 10 points or a degenerate spread.
std::optional<std::pair<double, double>> QuadricCurvatures(const Cloud& cloud,
                                                           const std::vector<int>& neighbours,
                                                           const Eigen::Vector3d& p,
                                                           const Eigen::Matrix3d& r) {
  if (neighbours.size() < 10) return std::nullopt;
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i : neighbours) {
    const pcl::PointXYZ& q = cloud.points[std::size_t(i)];
    const Eigen::Vector3d l = r.transpose() * (Eigen::Vector3d(q.x, q.y, q.z) - p);
    Eigen::Matrix<double, 6, 1> row;
    row << l.x() * l.x(), l.x() * l.y(), l.y() * l.y(), l.x(), l.y(), 1.0;
    normal += row * row.transpose();
    rhs += row * l.z();
  }
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> solver(normal);
  if (solver.info() != Eigen::Success || !(solver.rcond() > 1e-12)) return std::nullopt;
  const Eigen::Matrix<double, 6, 1> c = solver.solve(rhs);
  if (!c.allFinite()) return std::nullopt;
  Eigen::Matrix2d hessian;
  hessian << 2 * c(0), c(1), c(1), 2 * c(2);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(hessian);
  return std::pair(eig.eigenvalues()(1), eig.eigenvalues()(0));  // ascending: k1 is the second
}

int Bin(double value01, int bins) { return std::clamp(int(value01 * bins), 0, bins - 1); }

}  // namespace

void ShapeKeypointOptions::Check() const {
  auto fail = [](const char* field, const char* rule) {
    throw InputError(std::string("ShapeKeypointOptions.") + field + " must be " + rule);
  };
  if (!(voxel_m > 0)) fail("voxel_m", "> 0");
  if (!(salient_radius_m > voxel_m)) fail("salient_radius_m", "> voxel_m");
  if (!(non_max_radius_m > 0)) fail("non_max_radius_m", "> 0");
  if (!(gamma21 > 0 && gamma21 <= 1) || !(gamma32 > 0 && gamma32 <= 1)) fail("gamma*", "in (0, 1]");
  if (min_neighbors < 5) fail("min_neighbors", ">= 5");
  if (!(frame_radius_m > voxel_m)) fail("frame_radius_m", "> voxel_m");
  if (!(coarse_radius_m >= frame_radius_m)) fail("coarse_radius_m", ">= frame_radius_m");
  if (!(min_curvedness_per_m > 0)) fail("min_curvedness_per_m", "> 0");
  if (!(max_curvedness_per_m > min_curvedness_per_m))
    fail("max_curvedness_per_m", "> min_curvedness_per_m");
  if (shape_bins < 1 || curvedness_bins < 1 || coarse_shape_bins < 1) fail("*_bins", ">= 1");
  if (!(min_depth_m > 0) || !(max_depth_m > min_depth_m)) fail("min/max_depth_m", "0 < min < max");
  if (!(plane_distance_m > 0)) fail("plane_distance_m", "> 0");
  if (edge_window_px < 3 || edge_window_px % 2 == 0) fail("edge_window_px", "odd and >= 3");
  if (!(sigma_position_m > 0) || !(sigma_tilt_deg > 0) || !(sigma_turn_deg > 0))
    fail("sigma_*", "> 0");
}

double ShapeIndex(double k1_per_m, double k2_per_m) {
  return 2 / std::numbers::pi * std::atan2(k1_per_m + k2_per_m, k1_per_m - k2_per_m);
}

int ShapeWord(double k1_per_m, double k2_per_m, double coarse_shape_index,
              const ShapeKeypointOptions& options) {
  const double curvedness = std::sqrt(0.5 * (k1_per_m * k1_per_m + k2_per_m * k2_per_m));
  if (!(curvedness >= options.min_curvedness_per_m)) return -1;
  const int shape = Bin(0.5 * (ShapeIndex(k1_per_m, k2_per_m) + 1), options.shape_bins);
  const int curved = Bin(std::log(curvedness / options.min_curvedness_per_m) /
                             std::log(options.max_curvedness_per_m / options.min_curvedness_per_m),
                         options.curvedness_bins);
  const int coarse = Bin(0.5 * (coarse_shape_index + 1), options.coarse_shape_bins);
  return (shape * options.curvedness_bins + curved) * options.coarse_shape_bins + coarse;
}

std::vector<ShapeKeypoint> ExtractShapeKeypoints(const RgbdFrame& frame,
                                                 const ShapeKeypointOptions& options,
                                                 const KeypointOptions& edges,
                                                 const cv::Mat& mask) {
  options.Check();
  KeypointOptions edge_test = edges;
  edge_test.normal_window_px = options.edge_window_px;
  edge_test.depth_window_px = std::min(edge_test.depth_window_px, options.edge_window_px);
  std::vector<ShapeKeypoint> out;
  const cv::Mat& depth = frame.depth_m;
  if (depth.empty()) return out;
  POSEBENCH_CHECK(depth.type() == CV_32F) << "depth must be CV_32F";
  POSEBENCH_CHECK(mask.empty() || (mask.size() == depth.size() && mask.type() == CV_8U))
      << "mask must be CV_8U and frame-sized";
  Cloud::Ptr pixels(new Cloud);
  for (int v = 0; v < depth.rows; v += kStride)
    for (int u = 0; u < depth.cols; u += kStride) {
      const float z = depth.at<float>(v, u);
      if (!HasDepth(z) || !(z >= options.min_depth_m && z <= options.max_depth_m)) continue;
      if (!mask.empty() && !mask.at<std::uint8_t>(v, u)) continue;
      const Eigen::Vector3d x = frame.intrinsics.Unproject({double(u), double(v)}, z);
      pixels->points.emplace_back(float(x.x()), float(x.y()), float(x.z()));
    }
  pixels->width = std::uint32_t(pixels->points.size());
  pixels->height = 1;
  pixels->is_dense = true;
  if (pixels->points.size() < 50) return out;
  Cloud::Ptr cloud(new Cloud);
  {
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(pixels);
    const float leaf = float(options.voxel_m);
    grid.setLeafSize(leaf, leaf, leaf);
    grid.filter(*cloud);
  }
  // Scenes: the support plane and what lies within plane_distance_m of it go (the table has no
  // shape, and it is most of the points: ISS's cost). Training views come masked.
  if (mask.empty()) {
    std::vector<Eigen::Vector3f> points;
    points.reserve(cloud->points.size());
    for (const pcl::PointXYZ& p : cloud->points) points.emplace_back(p.x, p.y, p.z);
    if (const auto plane = FitSupportPlane(points, options.plane_distance_m)) {
      const Eigen::Vector3f n = plane->head<3>();
      const float offset = (*plane)(3), keep_above = float(options.plane_distance_m);
      Cloud::Ptr above(new Cloud);
      for (const pcl::PointXYZ& p : cloud->points)
        if (n.dot(Eigen::Vector3f(p.x, p.y, p.z)) + offset > keep_above) above->points.push_back(p);
      above->width = std::uint32_t(above->points.size());
      above->height = 1;
      above->is_dense = true;
      cloud = above;
    }
  }
  if (cloud->points.size() < 50) return out;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(cloud);

  // ISS warns on stderr for every point whose smallest eigenvalue rounds below zero (any plane):
  // noise for our users, so PCL's warnings are turned off (its errors still print).
  static std::once_flag quiet;
  std::call_once(quiet, [] { pcl::console::setVerbosityLevel(pcl::console::L_ERROR); });
  Cloud::Ptr keypoints(new Cloud);
  {
    pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ> iss;
    iss.setSearchMethod(tree);
    iss.setSalientRadius(options.salient_radius_m);
    iss.setNonMaxRadius(options.non_max_radius_m);
    iss.setThreshold21(options.gamma21);
    iss.setThreshold32(options.gamma32);
    iss.setMinNeighbors(options.min_neighbors);
    iss.setNumberOfThreads(1);  // the caller runs frames in parallel
    iss.setInputCloud(cloud);
    iss.compute(*keypoints);
  }
  if (keypoints->points.empty()) return out;

  pcl::PointCloud<pcl::ReferenceFrame> frames;
  {
    pcl::SHOTLocalReferenceFrameEstimation<pcl::PointXYZ, pcl::ReferenceFrame> lrf;
    lrf.setRadiusSearch(options.frame_radius_m);
    lrf.setInputCloud(keypoints);
    lrf.setSearchSurface(cloud);
    lrf.setSearchMethod(tree);
    lrf.compute(frames);
  }
  const double tilt = options.sigma_tilt_deg * kDegToRad, turn = options.sigma_turn_deg * kDegToRad;
  Matrix6d covariance = Matrix6d::Zero();
  covariance.diagonal() << Eigen::Vector3d::Constant(options.sigma_position_m *
                                                     options.sigma_position_m),
      tilt * tilt, tilt * tilt, turn * turn;
  std::vector<int> neighbours;
  std::vector<float> distances;
  for (std::size_t k = 0; k < keypoints->points.size() && k < frames.points.size(); ++k) {
    const pcl::PointXYZ& kp = keypoints->points[k];
    const pcl::ReferenceFrame& f = frames.points[k];
    Eigen::Matrix3d r;
    r.col(0) = Eigen::Vector3d(f.x_axis[0], f.x_axis[1], f.x_axis[2]);
    r.col(1) = Eigen::Vector3d(f.y_axis[0], f.y_axis[1], f.y_axis[2]);
    r.col(2) = Eigen::Vector3d(f.z_axis[0], f.z_axis[1], f.z_axis[2]);
    if (!r.allFinite() || !(std::abs(r.determinant() - 1) < 1e-3)) continue;  // no frame
    const Eigen::Vector3d p(kp.x, kp.y, kp.z);
    // z toward the camera, as the SIFT keypoints' (a turn of pi about x keeps the frame proper).
    if (r.col(2).dot(p) > 0) {
      r.col(1) = -r.col(1);
      r.col(2) = -r.col(2);
    }
    // Silhouettes move with the view: no keypoint on a depth edge.
    const Eigen::Vector2d pixel = frame.intrinsics.Project(p);
    SurfaceStatus status = SurfaceStatus::kNoDepth;
    if (!EstimateLocalSurface(depth, frame.intrinsics, pixel, edge_test, &status)) continue;
    if (tree->radiusSearch(kp, options.frame_radius_m, neighbours, distances) <= 0) continue;
    const auto fine = QuadricCurvatures(*cloud, neighbours, p, r);
    if (!fine) continue;
    double coarse_index = ShapeIndex(fine->first, fine->second);
    if (tree->radiusSearch(kp, options.coarse_radius_m, neighbours, distances) > 0)
      if (const auto coarse = QuadricCurvatures(*cloud, neighbours, p, r))
        coarse_index = ShapeIndex(coarse->first, coarse->second);
    const int word = ShapeWord(fine->first, fine->second, coarse_index, options);
    if (word < 0) continue;
    ShapeKeypoint s;
    s.word = word;
    s.keypoint.cam_from_keypoint = Pose(r, p);
    s.keypoint.covariance_in_keypoint = covariance;
    s.keypoint.pixel = pixel;
    out.push_back(s);
  }
  return out;
}

}  // namespace posebench::recognizer
