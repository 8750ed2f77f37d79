#include "recognizer/features/keypoints.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/random.h"
#include "tests/support/test_support.h"

namespace posebench::recognizer {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A blob texture SIFT likes: coarse random noise upsampled (smooth blobs of many sizes) plus
// fine noise, in color.
cv::Mat MakeTexture(std::mt19937_64& rng, int size_px) {
  cv::Mat texture(size_px, size_px, CV_32FC3, cv::Scalar(0, 0, 0));
  for (int cells : {8, 24, 72}) {
    cv::Mat coarse(cells, cells, CV_32FC3);
    for (int i = 0; i < cells * cells * 3; ++i) {
      coarse.ptr<float>(0)[i] = static_cast<float>(UniformIn(rng, -1, 1));
    }
    cv::Mat up;
    cv::resize(coarse, up, texture.size(), 0, 0, cv::INTER_CUBIC);
    texture += up * (cells == 72 ? 40.0 : 60.0);
  }
  texture += cv::Scalar(128, 128, 128);
  cv::Mat out;
  texture.convertTo(out, CV_8UC3);
  return out;
}

// Renders a textured square plane (side plane_size_m, centred at the plane frame's origin, lying
// in its z = 0 plane) with exact depth; pixels off the square have no depth and a gray color.
RgbdFrame RenderPlane(const CameraIntrinsics& intrinsics, const Pose& cam_from_plane,
                      const cv::Mat& texture, double plane_size_m) {
  const Eigen::Vector3d origin = cam_from_plane.translation();
  const Eigen::Matrix3d rotation = cam_from_plane.RotationMatrix();
  const Eigen::Vector3d normal = rotation.col(2);
  cv::Mat map_x(intrinsics.height_px, intrinsics.width_px, CV_32F, cv::Scalar(-1));
  cv::Mat map_y(intrinsics.height_px, intrinsics.width_px, CV_32F, cv::Scalar(-1));
  RgbdFrame frame;
  frame.intrinsics = intrinsics;
  frame.depth_m = cv::Mat(intrinsics.height_px, intrinsics.width_px, CV_32F, cv::Scalar(kNoDepth));
  for (int v = 0; v < intrinsics.height_px; ++v) {
    for (int u = 0; u < intrinsics.width_px; ++u) {
      const Eigen::Vector3d ray = intrinsics.Unproject(Eigen::Vector2d(u, v), 1.0);
      const double denominator = normal.dot(ray);
      if (std::abs(denominator) < 1e-12) continue;
      const double depth = normal.dot(origin) / denominator;
      if (depth <= 0) continue;
      const Eigen::Vector3d in_plane = rotation.transpose() * (depth * ray - origin);
      const double s = in_plane.x() / plane_size_m + 0.5, t = in_plane.y() / plane_size_m + 0.5;
      if (s < 0 || s > 1 || t < 0 || t > 1) continue;
      map_x.at<float>(v, u) = static_cast<float>(s * texture.cols - 0.5);
      map_y.at<float>(v, u) = static_cast<float>(t * texture.rows - 0.5);
      frame.depth_m.at<float>(v, u) = static_cast<float>(depth);
    }
  }
  cv::remap(texture, frame.color_bgr, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(128, 128, 128));
  return frame;
}

Pose PlanePose(double tilt_deg, const Eigen::Vector3d& tilt_axis, double distance_m) {
  // The plane's normal (its +z) points away from the camera before the tilt; the keypoints' z
  // must then come out as the negated normal.
  return Pose(Eigen::Quaterniond(Eigen::AngleAxisd(tilt_deg * kDeg, tilt_axis.normalized())),
              Eigen::Vector3d(0, 0, distance_m));
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

TEST(KeypointOptionsTest, CheckNamesTheField) {
  KeypointOptions options;
  EXPECT_NO_THROW(options.Check());
  options.normal_window_px = 8;
  try {
    options.Check();
    FAIL() << "even window accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("normal_window_px"), std::string::npos);
  }
  options = KeypointOptions();
  options.max_depth_m = 0.3;
  EXPECT_THROW(options.Check(), InputError);
}

TEST(KeypointsTest, TiltedPlaneGivesFramesOnThePlane) {
  std::mt19937_64 rng = testing::TestRng(1);
  const cv::Mat texture = MakeTexture(rng, 1024);
  const CameraIntrinsics intrinsics = CameraIntrinsics::KinectV1();
  const Pose cam_from_plane = PlanePose(35, Eigen::Vector3d(1, 0.5, 0), 1.0);
  const RgbdFrame frame = RenderPlane(intrinsics, cam_from_plane, texture, 1.5);
  const FrameFeatures features = ExtractFeatures(frame, KeypointOptions());

  ASSERT_GE(features.keypoints.size(), 50u);
  EXPECT_EQ(features.descriptors.rows, static_cast<int>(features.keypoints.size()));
  EXPECT_EQ(features.descriptors.cols, kSiftDescriptorSize);
  EXPECT_EQ(features.descriptors.type(), CV_32F);
  EXPECT_EQ(features.detected, static_cast<int>(features.keypoints.size()) +
                                   features.dropped_no_depth + features.dropped_grazing +
                                   features.dropped_edge);
  const Eigen::Vector3d plane_normal = cam_from_plane.RotationMatrix().col(2);
  const Eigen::Vector3d toward_camera =
      plane_normal.dot(cam_from_plane.translation()) > 0 ? -plane_normal : plane_normal;
  double max_distance_m = 0, max_normal_deg = 0, max_direction_deg = 0;
  for (const Keypoint6D& keypoint : features.keypoints) {
    const Eigen::Vector3d p = keypoint.cam_from_keypoint.translation();
    const Eigen::Matrix3d r = keypoint.cam_from_keypoint.RotationMatrix();
    max_distance_m =
        std::max(max_distance_m, std::abs(plane_normal.dot(p - cam_from_plane.translation())));
    max_normal_deg = std::max(max_normal_deg, AngleDeg(r.col(2), toward_camera));
    EXPECT_NEAR(r.col(0).dot(r.col(2)), 0.0, 1e-9);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
    // The keypoint projects to its pixel, and a step along x projects along the SIFT direction.
    EXPECT_LT((intrinsics.Project(p) - keypoint.pixel).norm(), 1e-6);
    const Eigen::Vector2d step = intrinsics.Project(p + 1e-4 * r.col(0)) - intrinsics.Project(p);
    const Eigen::Vector2d sift_direction(std::cos(keypoint.angle_deg * kDeg),
                                         std::sin(keypoint.angle_deg * kDeg));
    max_direction_deg = std::max(
        max_direction_deg, AngleDeg(Eigen::Vector3d(step.x(), step.y(), 0),
                                    Eigen::Vector3d(sift_direction.x(), sift_direction.y(), 0)));
    // The covariance is symmetric positive definite.
    const Matrix6d& c = keypoint.covariance_in_keypoint;
    EXPECT_LT((c - c.transpose()).norm(), 1e-15);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(c).eigenvalues().minCoeff(), 0.0);
  }
  std::printf(
      "tilted plane: %zu keypoints of %d; max distance to plane %.3g mm, max normal "
      "error %.3g deg, max direction error %.3g deg\n",
      features.keypoints.size(), features.detected, max_distance_m * 1e3, max_normal_deg,
      max_direction_deg);
  EXPECT_LT(max_distance_m, 0.001);
  EXPECT_LT(max_normal_deg, 2.0);
  EXPECT_LT(max_direction_deg, 1e-3);
}

TEST(KeypointsTest, RotatingTheImageRotatesTheKeypointFrames) {
  std::mt19937_64 rng = testing::TestRng(2);
  const cv::Mat texture = MakeTexture(rng, 1024);
  const CameraIntrinsics intrinsics = CameraIntrinsics::KinectV1();
  const RgbdFrame frame =
      RenderPlane(intrinsics, PlanePose(0, Eigen::Vector3d::UnitX(), 1.2), texture, 2.0);
  // Turning the image 90 degrees clockwise is turning the camera about its optical axis:
  // pixel (u, v) moves to (H-1-v, u), and x_in_cam2 = (-y, x, z)_in_cam1.
  RgbdFrame rotated;
  cv::rotate(frame.color_bgr, rotated.color_bgr, cv::ROTATE_90_CLOCKWISE);
  cv::rotate(frame.depth_m, rotated.depth_m, cv::ROTATE_90_CLOCKWISE);
  rotated.intrinsics = intrinsics;
  rotated.intrinsics.width_px = intrinsics.height_px;
  rotated.intrinsics.height_px = intrinsics.width_px;
  rotated.intrinsics.fx = intrinsics.fy;
  rotated.intrinsics.fy = intrinsics.fx;
  rotated.intrinsics.cx = intrinsics.height_px - 1 - intrinsics.cy;
  rotated.intrinsics.cy = intrinsics.cx;
  Eigen::Matrix3d cam2_from_cam1_rotation;
  cam2_from_cam1_rotation << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const Pose cam2_from_cam1(cam2_from_cam1_rotation, Eigen::Vector3d::Zero());

  const FrameFeatures a = ExtractFeatures(frame, KeypointOptions());
  const FrameFeatures b = ExtractFeatures(rotated, KeypointOptions());
  ASSERT_GE(a.keypoints.size(), 50u);
  std::vector<double> errors_deg;
  for (const Keypoint6D& ka : a.keypoints) {
    const Eigen::Vector2d expected(intrinsics.height_px - 1 - ka.pixel.y(), ka.pixel.x());
    const Keypoint6D* best = nullptr;
    double best_angle_deg = 1e9;
    for (const Keypoint6D& kb : b.keypoints) {
      if ((kb.pixel - expected).norm() > 0.5 || std::abs(kb.size_px / ka.size_px - 1) > 0.1) {
        continue;
      }
      const double d = std::abs(std::remainder(kb.angle_deg - ka.angle_deg - 90, 360));
      if (d < best_angle_deg) best_angle_deg = d, best = &kb;
    }
    if (best == nullptr || best_angle_deg > 20) continue;
    const Pose predicted = cam2_from_cam1 * ka.cam_from_keypoint;
    errors_deg.push_back(predicted.RotationAngleTo(best->cam_from_keypoint) / kDeg);
    // SIFT locates the two keypoints up to half a pixel apart (the pyramid's 2x subsampling is not
    // rotation symmetric): allow that much on the plane at 1.2 m.
    const double pixel_m = (best->pixel - expected).norm() * 1.2 / intrinsics.fx;
    EXPECT_LT(predicted.TranslationDistanceTo(best->cam_from_keypoint), pixel_m + 1e-4);
    // In each camera's own frame the x axes differ by 90 degrees about the (shared) normal.
    const Eigen::Matrix3d ra = ka.cam_from_keypoint.RotationMatrix();
    const Eigen::Matrix3d rb = best->cam_from_keypoint.RotationMatrix();
    EXPECT_NEAR(AngleDeg(ra.col(0), rb.col(0)), 90, 3 + best_angle_deg);
  }
  ASSERT_GE(errors_deg.size(), a.keypoints.size() / 3) << "too few keypoints matched";
  std::sort(errors_deg.begin(), errors_deg.end());
  const double median = errors_deg[errors_deg.size() / 2];
  const double p90 = errors_deg[errors_deg.size() * 9 / 10];
  std::printf(
      "90-degree rotation: %zu of %zu keypoints matched; frame rotation error median "
      "%.3g deg, 90th percentile %.3g deg\n",
      errors_deg.size(), a.keypoints.size(), median, p90);
  EXPECT_LT(median, 1.0);
  EXPECT_LT(p90, 5.0);
}

TEST(KeypointsTest, DepthEdgesAreDropped) {
  std::mt19937_64 rng = testing::TestRng(3);
  const CameraIntrinsics intrinsics = CameraIntrinsics::KinectV1();
  RgbdFrame frame;
  frame.intrinsics = intrinsics;
  cv::resize(MakeTexture(rng, 1024), frame.color_bgr, cv::Size(640, 480));
  frame.depth_m = cv::Mat(480, 640, CV_32F, cv::Scalar(1.0));
  frame.depth_m.colRange(320, 640).setTo(1.3);
  const KeypointOptions options;
  const FrameFeatures features = ExtractFeatures(frame, options);
  EXPECT_GT(features.dropped_edge, 0);
  ASSERT_GT(features.keypoints.size(), 20u);
  const int half = options.normal_window_px / 2;
  for (const Keypoint6D& keypoint : features.keypoints) {
    const long u0 = std::lround(keypoint.pixel.x());
    EXPECT_TRUE(u0 + half < 320 || u0 - half >= 320) << "kept at u = " << keypoint.pixel.x();
    const double z = keypoint.cam_from_keypoint.translation().z();
    EXPECT_NEAR(z, u0 < 320 ? 1.0 : 1.3, 1e-4);
  }
}

TEST(KeypointsTest, GrazingSurfacesAreDropped) {
  std::mt19937_64 rng = testing::TestRng(4);
  const cv::Mat texture = MakeTexture(rng, 2048);
  KeypointOptions options;
  const RgbdFrame frame = RenderPlane(CameraIntrinsics::KinectV1(),
                                      PlanePose(78, Eigen::Vector3d::UnitY(), 1.5), texture, 6.0);
  const FrameFeatures features = ExtractFeatures(frame, options);
  EXPECT_GT(features.dropped_grazing, 0);
  for (const Keypoint6D& keypoint : features.keypoints) {
    const Eigen::Vector3d p = keypoint.cam_from_keypoint.translation();
    const Eigen::Vector3d n = keypoint.cam_from_keypoint.RotationMatrix().col(2);
    EXPECT_LE(AngleDeg(-p, n), options.max_incidence_deg + 1e-6);
  }
  options.max_incidence_deg = 89;
  const FrameFeatures permissive = ExtractFeatures(frame, options);
  std::printf("78-degree plane: %d detected, %d grazing at 75 deg, %d at 89 deg\n",
              features.detected, features.dropped_grazing, permissive.dropped_grazing);
  EXPECT_LT(permissive.dropped_grazing, features.dropped_grazing);
}

TEST(KeypointsTest, MaskRestrictsKeypoints) {
  std::mt19937_64 rng = testing::TestRng(5);
  const RgbdFrame frame =
      RenderPlane(CameraIntrinsics::KinectV1(), PlanePose(20, Eigen::Vector3d::UnitX(), 1.0),
                  MakeTexture(rng, 1024), 2.0);
  cv::Mat mask(480, 640, CV_8U, cv::Scalar(0));
  mask(cv::Rect(100, 80, 200, 250)).setTo(255);
  const FrameFeatures all = ExtractFeatures(frame, KeypointOptions());
  const FrameFeatures masked = ExtractFeatures(frame, KeypointOptions(), mask);
  ASSERT_GT(masked.keypoints.size(), 5u);
  EXPECT_LT(masked.keypoints.size(), all.keypoints.size());
  for (const Keypoint6D& keypoint : masked.keypoints) {
    EXPECT_NE(mask.at<std::uint8_t>(static_cast<int>(std::lround(keypoint.pixel.y())),
                                    static_cast<int>(std::lround(keypoint.pixel.x()))),
              0);
  }
  EXPECT_THROW(ExtractFeatures(frame, KeypointOptions(), cv::Mat(10, 10, CV_8U)), InputError);
}

TEST(KeypointsTest, BadFramesAreInputErrors) {
  RgbdFrame frame;
  frame.color_bgr = cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(ExtractFeatures(frame, KeypointOptions()), InputError);  // no depth
  frame.depth_m = cv::Mat(240, 320, CV_32F, cv::Scalar(1.0));
  EXPECT_THROW(ExtractFeatures(frame, KeypointOptions()), InputError);  // size mismatch
  frame.depth_m = cv::Mat(480, 640, CV_32F, cv::Scalar(1.0));
  frame.color_bgr = cv::Mat(480, 640, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(ExtractFeatures(frame, KeypointOptions()), InputError);  // not BGR
}

TEST(KeypointsTest, BlankImageGivesEmptyFeatures) {
  RgbdFrame frame;
  frame.color_bgr = cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 120, 150));
  frame.depth_m = cv::Mat(480, 640, CV_32F, cv::Scalar(1.0));
  const FrameFeatures features = ExtractFeatures(frame, KeypointOptions());
  EXPECT_TRUE(features.keypoints.empty());
  EXPECT_EQ(features.detected, 0);
  EXPECT_EQ(features.descriptors.rows, 0);
  EXPECT_EQ(ExtractSiftDescriptors(frame.color_bgr, KeypointOptions()).rows, 0);
}

TEST(KeypointsTest, NoDepthDropsKeypoints) {
  std::mt19937_64 rng = testing::TestRng(6);
  RgbdFrame frame;
  cv::resize(MakeTexture(rng, 512), frame.color_bgr, cv::Size(640, 480));
  frame.depth_m = cv::Mat(480, 640, CV_32F, cv::Scalar(kNoDepth));
  frame.depth_m.rowRange(0, 240).setTo(5.0);  // beyond max_depth_m
  const FrameFeatures features = ExtractFeatures(frame, KeypointOptions());
  EXPECT_TRUE(features.keypoints.empty());
  EXPECT_GT(features.detected, 0);
  EXPECT_EQ(features.dropped_no_depth, features.detected);
}

TEST(KeypointsTest, IdenticalOnAnyThreadCount) {
  std::mt19937_64 rng = testing::TestRng(7);
  const RgbdFrame frame =
      RenderPlane(CameraIntrinsics::KinectV1(), PlanePose(30, Eigen::Vector3d(1, 1, 0), 1.1),
                  MakeTexture(rng, 1024), 2.0);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const FrameFeatures one = ExtractFeatures(frame, KeypointOptions());
  cv::setNumThreads(2);
  const FrameFeatures two = ExtractFeatures(frame, KeypointOptions());
  cv::setNumThreads(threads);
  ASSERT_EQ(one.keypoints.size(), two.keypoints.size());
  ASSERT_GT(one.keypoints.size(), 0u);
  for (std::size_t i = 0; i < one.keypoints.size(); ++i) {
    EXPECT_EQ(one.keypoints[i].pixel, two.keypoints[i].pixel);
    EXPECT_EQ(one.keypoints[i].angle_deg, two.keypoints[i].angle_deg);
    EXPECT_EQ(one.keypoints[i].cam_from_keypoint.ToMatrix(),
              two.keypoints[i].cam_from_keypoint.ToMatrix());
    EXPECT_EQ(one.keypoints[i].covariance_in_keypoint, two.keypoints[i].covariance_in_keypoint);
  }
  EXPECT_EQ(cv::norm(one.descriptors, two.descriptors, cv::NORM_INF), 0.0);
}

// Not a timed assertion: prints the cost of SIFT + lifting on a 640x480 frame.
TEST(KeypointsTest, PrintsTimePerFrame) {
  std::mt19937_64 rng = testing::TestRng(8);
  const RgbdFrame frame =
      RenderPlane(CameraIntrinsics::KinectV1(), PlanePose(25, Eigen::Vector3d(1, 0, 0), 1.0),
                  MakeTexture(rng, 1024), 2.0);
  const int runs = 3;
  FrameFeatures features;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < runs; ++i) features = ExtractFeatures(frame, KeypointOptions());
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const auto sift_start = std::chrono::steady_clock::now();
  for (int i = 0; i < runs; ++i) ExtractSiftDescriptors(frame.color_bgr, KeypointOptions());
  const double sift_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - sift_start)
          .count();
  std::printf(
      "640x480: SIFT + lift %.1f ms per frame (SIFT alone %.1f ms), %zu keypoints of %d, "
      "%d OpenCV threads\n",
      total_ms / runs, sift_ms / runs, features.keypoints.size(), features.detected,
      cv::getNumThreads());
  EXPECT_GT(features.keypoints.size(), 0u);
}

}  // namespace
}  // namespace posebench::recognizer
