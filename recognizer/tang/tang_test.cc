#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/rgbd_frame.h"
#include "recognizer/tang/tang.h"
#include "recognizer/tang/tang_geometry.h"

namespace posebench::recognizer {
namespace {

// An axis-aligned box of the given half sides around the origin, outward triangles.
void Box(const Eigen::Vector3f& half, std::vector<Eigen::Vector3f>* vertices,
         std::vector<std::array<std::uint32_t, 3>>* triangles) {
  vertices->clear();
  for (int i = 0; i < 8; ++i)
    vertices->emplace_back(i & 1 ? half.x() : -half.x(), i & 2 ? half.y() : -half.y(),
                           i & 4 ? half.z() : -half.z());
  *triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
}

// The first hit of a ray with a triangle (Moller-Trumbore), the ray's parameter or -1.
double RayTriangle(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                   const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = dir.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-15) return -1;
  const Eigen::Vector3d s = origin - a;
  const double u = s.dot(p) / det;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = dir.dot(q) / det;
  if (u < 0 || v < 0 || u + v > 1) return -1;
  return e2.dot(q) / det;
}

// The z-buffer equals the nearest ray-triangle hit at every pixel center of a turned box.
TEST(TangGeometryTest, RasterizedDepthIsTheFirstHitOfEachPixelRay) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  Box({0.05f, 0.08f, 0.03f}, &vertices, &triangles);
  CameraIntrinsics k;
  k.width_px = 160;
  k.height_px = 120;
  k.fx = k.fy = 150;
  k.cx = 79.5;
  k.cy = 59.5;
  const Pose cam_from_model(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 2, 0.5).normalized())),
      Eigen::Vector3d(0.01, -0.02, 0.6));
  const cv::Mat depth = RasterizeDepth(vertices, triangles, k, cam_from_model);
  int hits = 0, agree = 0;
  for (int v = 0; v < k.height_px; ++v)
    for (int u = 0; u < k.width_px; ++u) {
      const Eigen::Vector3d dir = k.Unproject(Eigen::Vector2d(u, v), 1.0);
      double nearest = -1;
      for (const auto& t : triangles) {
        const double s = RayTriangle(Eigen::Vector3d::Zero(), dir,
                                     cam_from_model * vertices[t[0]].cast<double>(),
                                     cam_from_model * vertices[t[1]].cast<double>(),
                                     cam_from_model * vertices[t[2]].cast<double>());
        if (s > 0 && (nearest < 0 || s < nearest)) nearest = s;
      }
      const float z = depth.at<float>(v, u);
      if (nearest < 0) {
        // Pixel centers on a triangle's very edge may go either way.
        agree += !HasDepth(z);
        continue;
      }
      ++hits;
      agree += HasDepth(z) && std::abs(z - nearest) < 1e-4;
    }
  EXPECT_GT(hits, 1000);
  EXPECT_GE(agree, k.width_px * k.height_px - 10);
}

TEST(TangGeometryTest, HueHistogramSoftBinsCircularlyAndNormalizes) {
  const HueOptions o;
  const auto bgr_of_hue = [](double hue_deg) {
    cv::Mat hsv(1, 1, CV_32FC3, cv::Scalar(float(hue_deg), 0.8f, 0.8f)), rgb;
    cv::cvtColor(hsv, rgb, cv::COLOR_HSV2BGR);
    const cv::Vec3f c = rgb.at<cv::Vec3f>(0, 0);
    return cv::Vec3b(cv::saturate_cast<std::uint8_t>(255 * c[0]),
                     cv::saturate_cast<std::uint8_t>(255 * c[1]),
                     cv::saturate_cast<std::uint8_t>(255 * c[2]));
  };
  // Hue 0 lies halfway between the centers of bins 24 (352.8 deg) and 0 (7.2 deg).
  const std::vector<cv::Vec3b> red = {cv::Vec3b(40, 40, 200)};
  HueHistogram h = ComputeHueHistogram(red, o);
  EXPECT_NEAR(h[0], h[24], 1e-5);
  EXPECT_NEAR(h[0], std::sqrt(0.5), 1e-5);
  // Hue 120 (green): 120 / 14.4 - 0.5 = 7.83 -> bins 7 and 8 with 0.17 and 0.83.
  const std::vector<cv::Vec3b> green = {cv::Vec3b(40, 200, 40)};
  h = ComputeHueHistogram(green, o);
  EXPECT_NEAR(h[8] / h[7], 5.0, 1e-3);  // 0.833 / 0.167
  // 359 and 1 deg both land in bins 24 and 0.
  const std::vector<cv::Vec3b> near_zero = {bgr_of_hue(359), bgr_of_hue(1)};
  h = ComputeHueHistogram(near_zero, o);
  double norm2 = 0;
  for (int i = 0; i < kHueHistogramSize; ++i) {
    norm2 += h[i] * h[i];
    if (i != 0 && i != 24) {
      EXPECT_EQ(h[i], 0) << i;
    }
  }
  EXPECT_NEAR(norm2, 1, 1e-5);
  // Gray has no hue (the low-saturation bin), a fully saturated colour the high one.
  const std::vector<cv::Vec3b> special = {cv::Vec3b(128, 128, 128), cv::Vec3b(0, 0, 255)};
  h = ComputeHueHistogram(special, o);
  EXPECT_NEAR(h[25], std::sqrt(0.5), 1e-5);
  EXPECT_NEAR(h[26], std::sqrt(0.5), 1e-5);
  EXPECT_EQ(SquaredDistance(h, h), 0);
  const std::vector<cv::Vec3b> none;
  h = ComputeHueHistogram(none, o);
  for (float value : h) EXPECT_EQ(value, 0);
}

// fn6's views: 36 x 9 histograms; of a ball red on one side and blue on the other, some views see
// mostly red and some mostly blue (visibility by the z-buffer).
TEST(TangGeometryTest, ViewHistogramsSeeTheVisibleSide) {
  std::vector<Eigen::Vector3f> points;
  std::vector<cv::Vec3b> colors;
  std::mt19937 rng(3);
  std::normal_distribution<float> normal;
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3f p(normal(rng), normal(rng), normal(rng));
    p = 0.05f * p.normalized();
    points.push_back(p);
    colors.push_back(p.x() > 0 ? cv::Vec3b(40, 40, 200) : cv::Vec3b(200, 40, 40));
  }
  const ViewHistogramOptions o;
  const std::vector<HueHistogram> views =
      ViewHistograms(points, colors, Eigen::Vector3f::UnitZ(), o);
  ASSERT_EQ(views.size(), 324u);
  // Red is bins 24 and 0; blue (hue 240) bins 16 and 17.
  double most_red = 0, least_red = 1;
  for (const HueHistogram& h : views) {
    const double red = h[0] * h[0] + h[24] * h[24];
    const double blue = h[16] * h[16] + h[17] * h[17];
    const double share = red / (red + blue);
    most_red = std::max(most_red, share);
    least_red = std::min(least_red, share);
  }
  std::printf("view histograms of a two-coloured ball: red share from %.3f to %.3f\n", least_red,
              most_red);
  EXPECT_GT(most_red, 0.9);
  EXPECT_LT(least_red, 0.1);
}

TangModel SmallModel() {
  TangModel m;
  m.obj_id = 7;
  m.name = "box";
  m.geometry = "exact";
  m.diameter_m = 0.2;
  m.box_min = Eigen::Vector3f(-0.05f, -0.08f, -0.03f);
  m.box_max = -m.box_min;
  Box(m.box_max, &m.mesh_vertices, &m.mesh_triangles);
  cv::RNG rng(5);
  m.descriptors = cv::Mat(20, kSiftDescriptorSize, CV_32F);
  for (int i = 0; i < 20; ++i) {
    m.feature_points.emplace_back(0.01f * i, 0, 0);
    for (int j = 0; j < kSiftDescriptorSize; ++j)
      m.descriptors.at<float>(i, j) = float(rng.uniform(0, 256));
    m.descriptors.row(i) *= 1 / cv::norm(m.descriptors.row(i));
  }
  m.view_histograms.assign(3, HueHistogram{});
  m.view_histograms[1][3] = 1;
  m.training_views = 12;
  return m;
}

TEST(TangModelFileTest, RoundTripAndBadFiles) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("tang_model_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const TangModel m = SmallModel();
  const std::filesystem::path path = TangModelPath(dir, m.obj_id);
  EXPECT_EQ(path.filename(), "obj_000007.tangmodel");
  SaveTangModel(m, path);
  const TangModel back = LoadTangModel(path);
  EXPECT_EQ(back.obj_id, 7);
  EXPECT_EQ(back.name, "box");
  EXPECT_EQ(back.mesh_triangles, m.mesh_triangles);
  EXPECT_EQ(back.feature_points.size(), 20u);
  EXPECT_EQ(back.view_histograms[1][3], 1);
  // Descriptors come back within the byte rounding of a unit vector x 512.
  EXPECT_LT(cv::norm(back.descriptors, m.descriptors, cv::NORM_INF), 2.0 / 512);
  EXPECT_EQ(LoadTangModels(dir).size(), 1u);
  // A truncated file: one line naming it.
  {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(path, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  try {
    LoadTangModel(path);
    ADD_FAILURE() << "a truncated file loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("obj_000007.tangmodel"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
  EXPECT_THROW(LoadTangModels(dir), InputError);
}

TEST(TangOptionsTest, ImpossibleSettingsAreRefused) {
  TangOptions o;
  o.ransac_confidence = 1;
  EXPECT_THROW(o.Check(), InputError);
  TangTrainOptions t;
  t.geometry = "guessed";
  try {
    t.Check();
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--tang-geometry"), std::string::npos);
  }
  EXPECT_THROW(TangRecognizer({}, TangOptions()), InputError);
}

}  // namespace
}  // namespace posebench::recognizer
