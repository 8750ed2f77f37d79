#include "eval/pose_error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Geometry>

#include "core/error.h"

namespace posebench::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// |v|, finite for every finite v: the plain norm squares and overflows to infinity beyond 1e154
// (an estimate 1e305 m off is a valid results CSV number), so it falls back to the stable norm
// there. The same bits as norm() wherever norm() is finite, so valid inputs score the same.
template <typename Vector>
double Length(const Vector& v) {
  const double length = v.norm();
  return std::isfinite(length) ? length : v.stableNorm();
}

// A static 3-D k-d tree over a point set for nearest-neighbour queries (what scipy's cKDTree
// does for bop_toolkit's adi). Built by median splits on the widest axis: O(n log n) to build,
// about O(log n) per query on surface samples.
class KdTree {
 public:
  explicit KdTree(std::span<const Eigen::Vector3d> points) : points_(points.begin(), points.end()) {
    order_.resize(points_.size());
    std::iota(order_.begin(), order_.end(), 0);
    nodes_.reserve(2 * points_.size() / kLeafSize + 2);
    if (!points_.empty()) Build(0, static_cast<int>(order_.size()));
  }

  // Distance from query to the closest point of the set (the set must not be empty).
  double NearestDistance(const Eigen::Vector3d& query) const {
    double best_sq = std::numeric_limits<double>::infinity();
    Search(0, query, best_sq);
    // Every squared distance overflowed: the query is beyond 1e154 of every point, so far that
    // the distance to any one of them is the nearest one to double precision (the points lie
    // within kMaxPlausibleDistanceM of each other).
    if (!std::isfinite(best_sq)) return Length(Eigen::Vector3d(points_[order_[0]] - query));
    return std::sqrt(best_sq);
  }

 private:
  static constexpr int kLeafSize = 8;
  struct Node {
    int begin, end;    // range in order_
    int axis = -1;     // -1: leaf
    double split = 0;  // coordinate of the split plane
    int left = -1, right = -1;
  };

  int Build(int begin, int end) {
    const int index = static_cast<int>(nodes_.size());
    nodes_.push_back(Node{begin, end});
    if (end - begin <= kLeafSize) return index;
    Eigen::Vector3d lo = points_[order_[begin]], hi = lo;
    for (int i = begin + 1; i < end; ++i) {
      lo = lo.cwiseMin(points_[order_[i]]);
      hi = hi.cwiseMax(points_[order_[i]]);
    }
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const int mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](int a, int b) { return points_[a][axis] < points_[b][axis]; });
    const double split = points_[order_[mid]][axis];
    const int left = Build(begin, mid);
    const int right = Build(mid, end);
    Node& node = nodes_[index];
    node.axis = axis;
    node.split = split;
    node.left = left;
    node.right = right;
    return index;
  }

  void Search(int index, const Eigen::Vector3d& query, double& best_sq) const {
    const Node& node = nodes_[index];
    if (node.axis < 0) {
      for (int i = node.begin; i < node.end; ++i)
        best_sq = std::min(best_sq, (points_[order_[i]] - query).squaredNorm());
      return;
    }
    // Points left of the split have coordinate <= split, right ones >= split (nth_element).
    const double offset = query[node.axis] - node.split;
    const int near = offset < 0 ? node.left : node.right;
    const int far = offset < 0 ? node.right : node.left;
    Search(near, query, best_sq);
    if (offset * offset < best_sq) Search(far, query, best_sq);
  }

  std::vector<Eigen::Vector3d> points_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

void CheckDepthMap(const cv::Mat& depth, const CameraIntrinsics& K, const char* name) {
  POSEBENCH_CHECK(depth.type() == CV_32F && depth.cols == K.width_px && depth.rows == K.height_px)
      << name << " must be CV_32F " << K.width_px << "x" << K.height_px << ", got type "
      << depth.type() << " " << depth.cols << "x" << depth.rows;
}

// misc.depth_im_to_dist_im_fast: distance from the camera center of the point seen at a pixel.
cv::Mat DistanceImage(const cv::Mat& depth_m, const CameraIntrinsics& K) {
  cv::Mat dist(depth_m.size(), CV_64F);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* depth_row = depth_m.ptr<float>(v);
    double* dist_row = dist.ptr<double>(v);
    const double y = (v - K.cy) / K.fy;
    for (int u = 0; u < depth_m.cols; ++u) {
      const double x = (u - K.cx) / K.fx;
      dist_row[u] = depth_row[u] * std::sqrt(x * x + y * y + 1.0);
    }
  }
  return dist;
}

std::vector<double> VsdImpl(const cv::Mat& est_depth_m, const cv::Mat& gt_depth_m,
                            const cv::Mat& scene_depth_m, const CameraIntrinsics& K, double delta_m,
                            double distance_divisor, std::span<const double> taus) {
  CheckDepthMap(est_depth_m, K, "est_depth_m");
  CheckDepthMap(gt_depth_m, K, "gt_depth_m");
  CheckDepthMap(scene_depth_m, K, "scene_depth_m");
  const cv::Mat dist_est = DistanceImage(est_depth_m, K);
  const cv::Mat dist_gt = DistanceImage(gt_depth_m, K);
  const cv::Mat dist_scene = DistanceImage(scene_depth_m, K);

  // Differences |d_gt - d_est| over the intersection of the visibility masks, divided by the
  // diameter when normalised (bop divides too, so the tau comparisons agree to the last bit).
  std::vector<double> dists;
  long union_count = 0, intersection_count = 0;
  for (int v = 0; v < K.height_px; ++v) {
    const double* est = dist_est.ptr<double>(v);
    const double* gt = dist_gt.ptr<double>(v);
    const double* scene = dist_scene.ptr<double>(v);
    for (int u = 0; u < K.width_px; ++u) {
      // visib_mode 'bop19': the object counts as visible where the scene has no depth, so shiny
      // objects the sensor misses are not penalised.
      const bool visib_gt = gt[u] > 0 && (gt[u] - scene[u] <= delta_m || scene[u] == 0);
      // Where the true pose is visible, the estimate is too (Hodan et al. ECCVW'16, eq. 14): an
      // estimate that hides behind the true surface is not excused as occluded.
      const bool visib_est =
          est[u] > 0 && (est[u] - scene[u] <= delta_m || scene[u] == 0 || visib_gt);
      if (visib_gt || visib_est) ++union_count;
      if (visib_gt && visib_est) {
        ++intersection_count;
        dists.push_back(std::abs(gt[u] - est[u]) / distance_divisor);
      }
    }
  }
  std::vector<double> errors;
  errors.reserve(taus.size());
  for (const double tau : taus) {
    if (union_count == 0) {
      errors.push_back(1.0);
      continue;
    }
    // Cost 'step': a pixel of the intersection costs 1 when its distances differ by tau or more.
    const long cost = std::count_if(dists.begin(), dists.end(), [&](double d) { return d >= tau; });
    errors.push_back(static_cast<double>(cost + union_count - intersection_count) /
                     static_cast<double>(union_count));
  }
  return errors;
}

std::vector<double> Arange(double start, double stop, double step) {
  // numpy.arange's values, start + i * step (not accumulated), so thresholds compare the same.
  std::vector<double> values;
  for (int i = 0; start + i * step < stop; ++i) values.push_back(start + i * step);
  return values;
}

}  // namespace

std::vector<Eigen::Vector3d> ModelPointsM(const Mesh& mesh_in_model) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(mesh_in_model.positions_m.size());
  for (const Eigen::Vector3f& p : mesh_in_model.positions_m) points.push_back(p.cast<double>());
  return points;
}

double RotationErrorDeg(const Pose& est, const Pose& gt) {
  // Same angle as bop's acos((trace(R_est R_gt^-1) - 1) / 2), without acos's loss near 0.
  return est.RotationAngleTo(gt) * 180.0 / kPi;
}

double TranslationErrorM(const Pose& est, const Pose& gt) {
  const double te = est.TranslationDistanceTo(gt);
  return std::isfinite(te) ? te : Length(Eigen::Vector3d(est.translation() - gt.translation()));
}

double Add(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> model_points_m) {
  POSEBENCH_CHECK(!model_points_m.empty()) << "ADD needs model points";
  double sum = 0;
  for (const Eigen::Vector3d& p : model_points_m) sum += Length(Eigen::Vector3d(est * p - gt * p));
  return sum / static_cast<double>(model_points_m.size());
}

double AddS(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> model_points_m) {
  POSEBENCH_CHECK(!model_points_m.empty()) << "ADD-S needs model points";
  // Querying in the model frame of the estimate is the same as transforming all points:
  // |gt x - est y| = |est^-1 gt x - y|, so the tree is built once on the model points.
  const KdTree tree(model_points_m);
  const Pose est_from_gt = est.Inverse() * gt;
  double sum = 0;
  for (const Eigen::Vector3d& p : model_points_m) sum += tree.NearestDistance(est_from_gt * p);
  return sum / static_cast<double>(model_points_m.size());
}

std::vector<Pose> SymmetryTransformations(const BopModelInfo& info, double max_sym_disc_step) {
  POSEBENCH_CHECK(max_sym_disc_step > 0) << "max_sym_disc_step must be positive";
  std::vector<Pose> discrete = {Pose::Identity()};
  discrete.insert(discrete.end(), info.symmetries.discrete.begin(), info.symmetries.discrete.end());

  std::vector<Pose> continuous;
  for (const BopContinuousSymmetry& sym : info.symmetries.continuous) {
    POSEBENCH_CHECK(sym.axis.norm() > 0) << "continuous symmetry with a zero axis";
    const int steps = static_cast<int>(std::ceil(kPi / max_sym_disc_step));
    const double step_rad = 2.0 * kPi / steps;
    for (int i = 0; i < steps; ++i) {
      const Eigen::Quaterniond rotation(Eigen::AngleAxisd(i * step_rad, sym.axis.normalized()));
      // Rotation about the axis through offset: x -> R (x - o) + o.
      continuous.emplace_back(rotation, sym.offset_m - rotation * sym.offset_m);
    }
  }
  if (continuous.empty()) return discrete;
  std::vector<Pose> all;
  all.reserve(discrete.size() * continuous.size());
  for (const Pose& d : discrete)
    for (const Pose& c : continuous) all.push_back(c * d);
  return all;
}

double Mssd(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> pts,
            std::span<const Pose> syms) {
  POSEBENCH_CHECK(!pts.empty() && !syms.empty()) << "MSSD needs points and symmetries";
  std::vector<Eigen::Vector3d> pts_est;
  pts_est.reserve(pts.size());
  for (const Eigen::Vector3d& p : pts) pts_est.push_back(est * p);
  double best = std::numeric_limits<double>::infinity();
  for (const Pose& sym : syms) {
    const Pose gt_sym = gt * sym;
    double worst_sq = 0;
    for (size_t i = 0; i < pts.size(); ++i)
      worst_sq = std::max(worst_sq, (pts_est[i] - gt_sym * pts[i]).squaredNorm());
    double worst = std::sqrt(worst_sq);
    if (!std::isfinite(worst)) {  // overflowed: again without squares
      worst = 0;
      for (size_t i = 0; i < pts.size(); ++i)
        worst = std::max(worst, Length(Eigen::Vector3d(pts_est[i] - gt_sym * pts[i])));
    }
    best = std::min(best, worst);
  }
  return best;
}

double Mspd(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> pts,
            std::span<const Pose> syms, const CameraIntrinsics& K) {
  POSEBENCH_CHECK(!pts.empty() && !syms.empty()) << "MSPD needs points and symmetries";
  // As misc.project_pts: a plain pinhole division, whatever the sign of Z.
  const auto project = [&K](const Eigen::Vector3d& x) {
    return Eigen::Vector2d(K.fx * x.x() / x.z() + K.cx, K.fy * x.y() / x.z() + K.cy);
  };
  std::vector<Eigen::Vector2d> proj_est;
  proj_est.reserve(pts.size());
  for (const Eigen::Vector3d& p : pts) proj_est.push_back(project(est * p));
  double best = std::numeric_limits<double>::infinity();
  for (const Pose& sym : syms) {
    const Pose gt_sym = gt * sym;
    double worst_sq = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      // A point in the camera's plane (Z = 0) projects to infinity, or to NaN at the center:
      // bop_toolkit's max is then NaN and the estimate wrong; std::max would drop the NaN.
      const double d_sq = (proj_est[i] - project(gt_sym * pts[i])).squaredNorm();
      worst_sq = std::max(worst_sq, std::isnan(d_sq) ? kInf : d_sq);
    }
    double worst = std::sqrt(worst_sq);
    if (std::isinf(worst)) {  // overflowed, or a point at infinity: again without squares
      worst = 0;
      for (size_t i = 0; i < pts.size(); ++i) {
        const double d = Length(Eigen::Vector2d(proj_est[i] - project(gt_sym * pts[i])));
        worst = std::max(worst, std::isnan(d) ? kInf : d);
      }
    }
    best = std::min(best, worst);
  }
  return best;
}

std::vector<double> Vsd(const cv::Mat& est_depth_m, const cv::Mat& gt_depth_m,
                        const cv::Mat& scene_depth_m, const CameraIntrinsics& K, double delta_m,
                        std::span<const double> taus_m) {
  return VsdImpl(est_depth_m, gt_depth_m, scene_depth_m, K, delta_m, 1.0, taus_m);
}

std::vector<double> VsdNormalized(const cv::Mat& est_depth_m, const cv::Mat& gt_depth_m,
                                  const cv::Mat& scene_depth_m, const CameraIntrinsics& K,
                                  double delta_m, double diameter_m,
                                  std::span<const double> taus_fraction) {
  POSEBENCH_CHECK(diameter_m > 0) << "VSD normalised by a diameter of " << diameter_m;
  return VsdImpl(est_depth_m, gt_depth_m, scene_depth_m, K, delta_m, diameter_m, taus_fraction);
}

std::vector<double> BopVsdTaus() { return Arange(0.05, 0.51, 0.05); }
std::vector<double> BopVsdThresholds() { return Arange(0.05, 0.51, 0.05); }
std::vector<double> BopMssdThresholds() { return Arange(0.05, 0.51, 0.05); }
std::vector<double> BopMspdThresholdsPx() { return Arange(5, 51, 5); }

}  // namespace posebench::eval
