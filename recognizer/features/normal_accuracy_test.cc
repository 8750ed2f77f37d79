// Measures surface-normal accuracy and cost at keypoint-like pixels: our per-pixel PCA plane fit
// (EstimateLocalSurface) against PCL's integral-image normals over the whole image, on analytic
// depth maps (tilted plane, sphere, cylinder), exact and with Kinect-like noise (Nguyen sigma_z
// and 1/8-pixel disparity quantisation). Prints the figures; asserts only what must hold.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "core/random.h"
#include "recognizer/features/keypoints.h"
#include "tests/support/test_support.h"

namespace posebench::recognizer {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// An analytic surface: per pixel, the depth and the true normal (facing the camera), or nothing.
struct Surface {
  std::string name;
  std::function<bool(const Eigen::Vector3d& ray, double* depth, Eigen::Vector3d* normal)> hit;
};

Surface Plane() {
  const Eigen::Vector3d n = Eigen::AngleAxisd(40 * kDeg, Eigen::Vector3d(1, 0.3, 0).normalized()) *
                            Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d origin(0, 0, 1.2);
  return {"plane 40deg @1.2m",
          [=](const Eigen::Vector3d& ray, double* depth, Eigen::Vector3d* normal) {
            *depth = n.dot(origin) / n.dot(ray);
            *normal = n;
            return *depth > 0;
          }};
}

Surface Sphere() {
  const Eigen::Vector3d centre(0.02, -0.01, 1.0);
  const double radius = 0.15;
  return {"sphere r=0.15m @1m",
          [=](const Eigen::Vector3d& ray, double* depth, Eigen::Vector3d* normal) {
            // |t ray - c|^2 = r^2, nearest root.
            const double a = ray.squaredNorm(), b = -2 * ray.dot(centre);
            const double c = centre.squaredNorm() - radius * radius;
            const double disc = b * b - 4 * a * c;
            if (disc < 0) return false;
            *depth = (-b - std::sqrt(disc)) / (2 * a);
            *normal = (*depth * ray - centre).normalized();
            return true;
          }};
}

Surface Cylinder() {
  // Vertical axis (camera y) through (0, *, 1.0), radius 0.1 m.
  const double cx = 0.0, cz = 1.0, radius = 0.1;
  return {"cylinder r=0.1m @1m",
          [=](const Eigen::Vector3d& ray, double* depth, Eigen::Vector3d* normal) {
            const double a = ray.x() * ray.x() + ray.z() * ray.z();
            const double b = -2 * (ray.x() * cx + ray.z() * cz);
            const double c = cx * cx + cz * cz - radius * radius;
            const double disc = b * b - 4 * a * c;
            if (disc < 0) return false;
            *depth = (-b - std::sqrt(disc)) / (2 * a);
            const Eigen::Vector3d p = *depth * ray;
            *normal = Eigen::Vector3d(p.x() - cx, 0, p.z() - cz).normalized();
            return true;
          }};
}

struct Rendered {
  cv::Mat depth_m, exact_depth_m;
  std::vector<Eigen::Vector3d> normals;  // per pixel, row-major; zero where no surface
};

Rendered Render(const Surface& surface, const CameraIntrinsics& k, bool noisy,
                std::mt19937_64& rng) {
  Rendered out;
  out.depth_m = cv::Mat(k.height_px, k.width_px, CV_32F, cv::Scalar(kNoDepth));
  out.normals.assign(static_cast<std::size_t>(k.width_px) * k.height_px, Eigen::Vector3d::Zero());
  constexpr double kFocalTimesBaseline = 580.0 * 0.075;  // Kinect v1 disparity model (D2)
  for (int v = 0; v < k.height_px; ++v) {
    for (int u = 0; u < k.width_px; ++u) {
      double z;
      Eigen::Vector3d n;
      if (!surface.hit(k.Unproject(Eigen::Vector2d(u, v), 1.0), &z, &n)) continue;
      if (noisy) {
        z += (0.0012 + 0.0019 * (z - 0.4) * (z - 0.4)) * StandardNormal(rng);
        const double disparity = std::round(8 * kFocalTimesBaseline / z) / 8;
        z = kFocalTimesBaseline / disparity;
      }
      out.depth_m.at<float>(v, u) = static_cast<float>(z);
      out.normals[static_cast<std::size_t>(v) * k.width_px + u] = n;
    }
  }
  return out;
}

struct Stats {
  double mean_deg = 0, median_deg = 0, p90_deg = 0;
  int failed = 0;
};
Stats Summarise(std::vector<double> errors, int failed) {
  Stats s;
  s.failed = failed;
  if (errors.empty()) return s;
  std::sort(errors.begin(), errors.end());
  for (double e : errors) s.mean_deg += e;
  s.mean_deg /= errors.size();
  s.median_deg = errors[errors.size() / 2];
  s.p90_deg = errors[errors.size() * 9 / 10];
  return s;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

TEST(NormalAccuracyTest, PerKeypointFitAgainstPclIntegralImage) {
  const CameraIntrinsics k = CameraIntrinsics::KinectV1();
  std::mt19937_64 rng = testing::TestRng(11);
  std::printf("%-22s %-5s %-28s %8s %8s %8s %6s %10s\n", "surface", "noise", "method", "mean",
              "median", "p90", "fail", "time");
  double exact_plane_ours_deg = 1e9, noisy_plane_ours_deg = 1e9, noisy_plane_pcl_deg = 0;
  for (const Surface& surface : {Plane(), Sphere(), Cylinder()}) {
    for (const bool noisy : {false, true}) {
      const Rendered r = Render(surface, k, noisy, rng);
      // Sample pixels whose 21x21 window lies entirely on the surface, incidence < 70 deg, so
      // every method sees the same full-support cases (edges are tested in keypoints_test).
      std::vector<Eigen::Vector2i> samples;
      for (int attempt = 0; attempt < 200000 && samples.size() < 1000; ++attempt) {
        const int u = 10 + static_cast<int>(Uniform01(rng) * (k.width_px - 20));
        const int v = 10 + static_cast<int>(Uniform01(rng) * (k.height_px - 20));
        bool full = true;
        for (int dv = -10; dv <= 10 && full; ++dv) {
          for (int du = -10; du <= 10 && full; ++du) {
            full = HasDepth(r.depth_m.at<float>(v + dv, u + du));
          }
        }
        if (!full) continue;
        const Eigen::Vector3d n = r.normals[static_cast<std::size_t>(v) * k.width_px + u];
        const Eigen::Vector3d ray = k.Unproject(Eigen::Vector2d(u, v), 1.0).normalized();
        if (AngleDeg(n, -ray) > 70) continue;
        samples.emplace_back(u, v);
      }
      ASSERT_GT(samples.size(), 200u) << surface.name;
      auto truth = [&](const Eigen::Vector2i& s) {
        return r.normals[static_cast<std::size_t>(s.y()) * k.width_px + s.x()];
      };
      auto print = [&](const std::string& method, const Stats& s, const std::string& time) {
        std::printf("%-22s %-5s %-28s %8.3f %8.3f %8.3f %6d %10s\n", surface.name.c_str(),
                    noisy ? "yes" : "no", method.c_str(), s.mean_deg, s.median_deg, s.p90_deg,
                    s.failed, time.c_str());
      };

      // (a) PCL integral-image normals over the whole image.
      pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
      cloud->width = k.width_px;
      cloud->height = k.height_px;
      cloud->is_dense = false;
      cloud->points.resize(static_cast<std::size_t>(k.width_px) * k.height_px);
      for (int v = 0; v < k.height_px; ++v) {
        for (int u = 0; u < k.width_px; ++u) {
          const float z = r.depth_m.at<float>(v, u);
          pcl::PointXYZ& p = cloud->at(u, v);
          if (!HasDepth(z)) {
            p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
            continue;
          }
          const Eigen::Vector3d q = k.Unproject(Eigen::Vector2d(u, v), z);
          p.x = static_cast<float>(q.x());
          p.y = static_cast<float>(q.y());
          p.z = static_cast<float>(q.z());
        }
      }
      using Ne = pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal>;
      for (const auto& [method, label] :
           {std::pair{Ne::AVERAGE_3D_GRADIENT, "PCL AVERAGE_3D_GRADIENT"},
            std::pair{Ne::COVARIANCE_MATRIX, "PCL COVARIANCE_MATRIX"}}) {
        for (const float smoothing : {10.0f, 20.0f}) {
          Ne estimator;
          estimator.setNormalEstimationMethod(method);
          estimator.setMaxDepthChangeFactor(0.02f);
          estimator.setNormalSmoothingSize(smoothing);
          estimator.setInputCloud(cloud);
          pcl::PointCloud<pcl::Normal> normals;
          const auto start = std::chrono::steady_clock::now();
          estimator.compute(normals);
          const double ms =
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                  .count();
          std::vector<double> errors;
          int failed = 0;
          for (const Eigen::Vector2i& s : samples) {
            const pcl::Normal& n = normals.at(s.x(), s.y());
            if (!std::isfinite(n.normal_x)) {
              ++failed;
              continue;
            }
            errors.push_back(
                AngleDeg(Eigen::Vector3d(n.normal_x, n.normal_y, n.normal_z), truth(s)));
          }
          const Stats stats = Summarise(errors, failed);
          char time[32];
          std::snprintf(time, sizeof(time), "%.1fms/img", ms);
          print(std::string(label) + " s=" + std::to_string(static_cast<int>(smoothing)), stats,
                time);
          if (noisy && surface.name.starts_with("plane") && method == Ne::AVERAGE_3D_GRADIENT &&
              smoothing == 10.0f) {
            noisy_plane_pcl_deg = stats.median_deg;
          }
        }
      }

      // (b) Our per-keypoint PCA fit at the sampled pixels only.
      for (const int window : {7, 11, 15, 21}) {
        KeypointOptions options;
        options.normal_window_px = window;
        std::vector<double> errors, position_errors_mm, median_depth_errors_mm;
        int failed = 0;
        const auto start = std::chrono::steady_clock::now();
        for (const Eigen::Vector2i& s : samples) {
          SurfaceStatus status;
          const std::optional<LocalSurface> local =
              EstimateLocalSurface(r.depth_m, k, s.cast<double>(), options, &status);
          if (!local) {
            ++failed;
            continue;
          }
          errors.push_back(AngleDeg(local->normal_in_cam, truth(s)));
          double z_true;
          Eigen::Vector3d n_true;
          const Eigen::Vector3d ray = k.Unproject(s.cast<double>(), 1.0);
          surface.hit(ray, &z_true, &n_true);
          position_errors_mm.push_back((local->point_in_cam - z_true * ray).norm() * 1e3);
          median_depth_errors_mm.push_back((local->median_depth_m * ray - z_true * ray).norm() *
                                           1e3);
        }
        const double us =
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
                .count() /
            samples.size();
        const Stats stats = Summarise(errors, failed);
        char time[32];
        std::snprintf(time, sizeof(time), "%.1fus/kp", us);
        print("ours PCA w=" + std::to_string(window), stats, time);
        const Stats position = Summarise(position_errors_mm, 0);
        const Stats median_depth = Summarise(median_depth_errors_mm, 0);
        std::printf(
            "%-22s %-5s %-28s position error (mm): plane-fit median %.3f p90 %.3f; "
            "median-depth median %.3f p90 %.3f\n",
            "", "", "", position.median_deg, position.p90_deg, median_depth.median_deg,
            median_depth.p90_deg);
        if (window == KeypointOptions().normal_window_px && surface.name.starts_with("plane")) {
          (noisy ? noisy_plane_ours_deg : exact_plane_ours_deg) = stats.median_deg;
        }
      }
    }
  }
  EXPECT_LT(exact_plane_ours_deg, 0.01);
  EXPECT_LT(noisy_plane_ours_deg, 3.0);
  EXPECT_LE(noisy_plane_ours_deg, noisy_plane_pcl_deg);
}

}  // namespace
}  // namespace posebench::recognizer
