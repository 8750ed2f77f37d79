#include "recognizer/liu/liu_sampling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include <Eigen/Geometry>

#include "core/error.h"
#include "core/random.h"

namespace posebench::recognizer {

std::vector<int> FarthestPointSample(std::span<const Eigen::Vector3f> points, int count,
                                     int start) {
  const int size = static_cast<int>(points.size());
  std::vector<int> chosen;
  if (size == 0 || count <= 0) return chosen;
  POSEBENCH_CHECK(start >= 0 && start < size);
  if (count >= size) {
    chosen.resize(static_cast<std::size_t>(size));
    std::iota(chosen.begin(), chosen.end(), 0);
    return chosen;
  }
  chosen.reserve(static_cast<std::size_t>(count));
  std::vector<float> distance(static_cast<std::size_t>(size), std::numeric_limits<float>::max());
  int next = start;
  for (int k = 0; k < count; ++k) {
    chosen.push_back(next);
    const Eigen::Vector3f c = points[static_cast<std::size_t>(next)];
    float best = -1.0f;
    int best_index = 0;
    for (int i = 0; i < size; ++i) {
      float& d = distance[static_cast<std::size_t>(i)];
      d = std::min(d, (points[static_cast<std::size_t>(i)] - c).squaredNorm());
      if (d > best) {  // strict: ties keep the lowest index
        best = d;
        best_index = i;
      }
    }
    next = best_index;
  }
  return chosen;
}

std::vector<int> RandomSample(int size, int count, std::uint64_t seed) {
  std::vector<int> all(static_cast<std::size_t>(std::max(size, 0)));
  std::iota(all.begin(), all.end(), 0);
  count = std::min(count, size);
  std::mt19937_64 rng(seed);
  // A partial Fisher-Yates shuffle: the first `count` are a uniform draw without replacement.
  for (int i = 0; i < count; ++i) {
    std::swap(all[static_cast<std::size_t>(i)],
              all[static_cast<std::size_t>(UniformInt(rng, i, size - 1))]);
  }
  all.resize(static_cast<std::size_t>(std::max(count, 0)));
  return all;
}

namespace {
bool Kept(const OrganizedCloud& cloud, const cv::Mat& keep, int pixel) {
  if (!cloud.valid[static_cast<std::size_t>(pixel)]) return false;
  return keep.empty() || keep.ptr<std::uint8_t>(pixel / cloud.width)[pixel % cloud.width] != 0;
}
}  // namespace

std::vector<int> KeypointCandidates(const OrganizedCloud& cloud, const cv::Mat& keep,
                                    int stride_px) {
  POSEBENCH_CHECK(stride_px >= 1);
  POSEBENCH_CHECK(keep.empty() ||
                  (keep.type() == CV_8U && keep.rows == cloud.height && keep.cols == cloud.width));
  std::vector<int> out;
  for (int v = 0; v < cloud.height; v += stride_px)
    for (int u = 0; u < cloud.width; u += stride_px)
      if (Kept(cloud, keep, cloud.pixel(u, v))) out.push_back(cloud.pixel(u, v));
  return out;
}

std::vector<int> GroupSphere(const OrganizedCloud& cloud, const CameraIntrinsics& intrinsics,
                             const cv::Mat& keep, int center, float radius_m, int stride_px) {
  POSEBENCH_CHECK(stride_px >= 1 && radius_m > 0.0f);
  const Eigen::Vector3f c = cloud.points[static_cast<std::size_t>(center)];
  POSEBENCH_CHECK(std::isfinite(c.z()));
  // The ball's image lies within r f / (z - r) pixels of the center's pixel (its nearest points
  // project farthest); a ball reaching the camera plane takes the whole image.
  const double near_z = static_cast<double>(c.z()) - radius_m;
  const double f = std::max(intrinsics.fx, intrinsics.fy);
  const int reach = near_z > 1e-3 ? static_cast<int>(std::ceil(radius_m * f / near_z)) + 1
                                  : std::max(cloud.width, cloud.height);
  const int cu = center % cloud.width, cv_ = center / cloud.width;
  const int u0 = std::max(0, cu - reach), u1 = std::min(cloud.width - 1, cu + reach);
  const int v0 = std::max(0, cv_ - reach), v1 = std::min(cloud.height - 1, cv_ + reach);
  const float r2 = radius_m * radius_m;
  std::vector<int> out;
  // The grid stays anchored at the center pixel, so the keypoint itself is always in.
  const int first_v = v0 + ((cv_ - v0) % stride_px), first_u = u0 + ((cu - u0) % stride_px);
  for (int v = first_v; v <= v1; v += stride_px)
    for (int u = first_u; u <= u1; u += stride_px) {
      const int p = cloud.pixel(u, v);
      if (!Kept(cloud, keep, p)) continue;
      if ((cloud.points[static_cast<std::size_t>(p)] - c).squaredNorm() <= r2) out.push_back(p);
    }
  return out;
}

int AppendSphereFeatures(const OrganizedCloud& cloud, const cv::Mat& color_bgr,
                         std::span<const int> pixels, int center, float radius_m, int n, bool fill,
                         std::uint64_t seed, std::vector<float>* out) {
  POSEBENCH_CHECK(n >= 1 && radius_m > 0.0f && !pixels.empty());
  POSEBENCH_CHECK(color_bgr.empty() ||
                  (color_bgr.type() == CV_8UC3 && color_bgr.rows == cloud.height &&
                   color_bgr.cols == cloud.width));
  std::vector<int> chosen;
  if (static_cast<int>(pixels.size()) > n) {
    std::vector<Eigen::Vector3f> points;
    points.reserve(pixels.size());
    int start = 0;
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      points.push_back(cloud.points[static_cast<std::size_t>(pixels[i])]);
      if (pixels[i] == center) start = static_cast<int>(i);
    }
    for (const int i : FarthestPointSample(points, n, start))
      chosen.push_back(pixels[static_cast<std::size_t>(i)]);
  } else {
    chosen.assign(pixels.begin(), pixels.end());
    if (fill) {
      std::mt19937_64 rng(seed);
      const int m = static_cast<int>(pixels.size());
      while (static_cast<int>(chosen.size()) < n)
        chosen.push_back(pixels[static_cast<std::size_t>(UniformInt(rng, 0, m - 1))]);
    }
  }
  const Eigen::Vector3f c = cloud.points[static_cast<std::size_t>(center)];
  const float inv_r = 1.0f / radius_m;
  for (const int p : chosen) {
    const Eigen::Vector3f x = (cloud.points[static_cast<std::size_t>(p)] - c) * inv_r;
    const Eigen::Vector3f& normal = cloud.normals[static_cast<std::size_t>(p)];
    float rgb[3] = {0.5f, 0.5f, 0.5f};  // no color image: a neutral grey
    if (!color_bgr.empty()) {
      const cv::Vec3b bgr = color_bgr.at<cv::Vec3b>(p / cloud.width, p % cloud.width);
      for (int k = 0; k < 3; ++k) rgb[k] = static_cast<float>(bgr[2 - k]) / 255.0f;
    }
    out->insert(out->end(),
                {x.x(), x.y(), x.z(), rgb[0], rgb[1], rgb[2], normal.x(), normal.y(), normal.z()});
  }
  return static_cast<int>(chosen.size());
}

void RotateSphereFeatures(std::span<float> features, const Eigen::Matrix3f& rotation) {
  POSEBENCH_CHECK(features.size() % kLiuPointFeatures == 0);
  for (std::size_t i = 0; i < features.size(); i += kLiuPointFeatures) {
    for (const std::size_t k : {std::size_t{0}, std::size_t{6}}) {
      Eigen::Map<Eigen::Vector3f> v(&features[i + k]);
      v = rotation * Eigen::Vector3f(v);
    }
  }
}

void RotateAboutOpticalAxis(std::span<float> features, double angle_rad) {
  RotateSphereFeatures(features,
                       Eigen::AngleAxisf(static_cast<float>(angle_rad), Eigen::Vector3f::UnitZ())
                           .toRotationMatrix());
}

}  // namespace posebench::recognizer
