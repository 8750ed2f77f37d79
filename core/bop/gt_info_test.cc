#include "core/bop/gt_info.h"

#include <array>
#include <cstdint>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace posebench {
namespace {

// ---------------------------------------------------------------------------------------------
// Visibility as bop_toolkit computes it.

CameraIntrinsics TinyCamera() {
  CameraIntrinsics camera;
  camera.fx = camera.fy = 10;
  camera.cx = 20;
  camera.cy = 10;
  camera.width_px = 41;
  camera.height_px = 21;
  return camera;
}

TEST(GtInfoTest, OccluderOverHalfTheObjectGivesHalfVisible) {
  const CameraIntrinsics camera = TinyCamera();
  cv::Mat object(21, 41, CV_32F, cv::Scalar(0));
  object(cv::Rect(10, 5, 10, 10)).setTo(1.0);
  cv::Mat scene = object.clone();
  scene.setTo(2.0, object == 0);             // a wall behind
  scene(cv::Rect(10, 5, 5, 10)).setTo(0.5);  // occluder over the left half
  cv::Mat mask, mask_visib;
  const BopGroundTruthInfo info = ComputeGroundTruthInfo(scene, object, camera, &mask, &mask_visib);
  EXPECT_EQ(info.px_count_all, 100);
  EXPECT_EQ(info.px_count_valid, 100);
  EXPECT_EQ(info.px_count_visib, 50);
  EXPECT_DOUBLE_EQ(info.visib_fract, 0.5);
  EXPECT_EQ(info.bbox_obj, (std::array<int, 4>{10, 5, 9, 9}));  // w = max - min, as BOP
  EXPECT_EQ(info.bbox_visib, (std::array<int, 4>{15, 5, 4, 9}));
  EXPECT_EQ(cv::countNonZero(mask), 100);
  EXPECT_EQ(cv::countNonZero(mask_visib), 50);
  EXPECT_EQ(mask_visib.at<std::uint8_t>(5, 15), 255);
  EXPECT_EQ(mask_visib.at<std::uint8_t>(5, 14), 0);
}

TEST(GtInfoTest, MissingSceneDepthCountsAsVisibleButNotValid) {
  const CameraIntrinsics camera = TinyCamera();
  cv::Mat object(21, 41, CV_32F, cv::Scalar(0));
  object(cv::Rect(10, 5, 10, 10)).setTo(1.0);
  cv::Mat scene(21, 41, CV_32F, cv::Scalar(0.5));
  scene(cv::Rect(10, 5, 10, 10)).setTo(0);  // no depth where the object is
  scene.at<float>(5, 10) = 0.5f;            // except one occluded pixel
  const BopGroundTruthInfo info = ComputeGroundTruthInfo(scene, object, camera, nullptr, nullptr);
  EXPECT_EQ(info.px_count_all, 100);
  EXPECT_EQ(info.px_count_valid, 1);
  EXPECT_EQ(info.px_count_visib, 99);
  EXPECT_DOUBLE_EQ(info.visib_fract, 0.99);
  // And no depth map at all: everything visible.
  EXPECT_EQ(ComputeGroundTruthInfo(cv::Mat(), object, camera, nullptr, nullptr).px_count_visib,
            100);
}

TEST(GtInfoTest, VisibilityTestsDistancesAlongTheRayWithFifteenMillimeters) {
  const CameraIntrinsics camera = TinyCamera();
  cv::Mat object(21, 41, CV_32F, cv::Scalar(0));
  cv::Mat scene(21, 41, CV_32F, cv::Scalar(0));
  // At the principal point distance = depth; at column 30 the ray is sqrt(2) longer than Z.
  object.at<float>(10, 20) = object.at<float>(10, 30) = 1.0f;
  scene.at<float>(10, 20) = scene.at<float>(10, 30) = 0.988f;  // 12 mm in Z
  cv::Mat mask_visib;
  BopGroundTruthInfo info = ComputeGroundTruthInfo(scene, object, camera, nullptr, &mask_visib);
  EXPECT_EQ(mask_visib.at<std::uint8_t>(10, 20), 255);  // 12 mm <= 15 mm
  EXPECT_EQ(mask_visib.at<std::uint8_t>(10, 30), 0);    // 12 * sqrt(2) = 17 mm > 15 mm
  EXPECT_EQ(info.px_count_visib, 1);
  // The threshold itself: 14.9 mm visible, 15.1 mm not (at the principal point).
  object.at<float>(10, 30) = 0;
  scene.at<float>(10, 20) = 1.0f - 0.0149f;
  EXPECT_EQ(ComputeGroundTruthInfo(scene, object, camera, nullptr, nullptr).px_count_visib, 1);
  scene.at<float>(10, 20) = 1.0f - 0.0151f;
  info = ComputeGroundTruthInfo(scene, object, camera, nullptr, nullptr);
  EXPECT_EQ(info.px_count_visib, 0);
  // Nothing visible: both boxes stay -1, as calc_gt_info.py leaves them.
  EXPECT_EQ(info.bbox_obj, (std::array<int, 4>{-1, -1, -1, -1}));
  EXPECT_EQ(info.bbox_visib, (std::array<int, 4>{-1, -1, -1, -1}));
  EXPECT_EQ(info.visib_fract, 0.0);
}

TEST(GtInfoTest, TruncatedObjectCountsItsWholeSilhouetteOnALargerCanvas) {
  const CameraIntrinsics camera = TinyCamera();
  // bop_toolkit's canvas: 3x the frame, the frame at (width, height).
  cv::Mat canvas(63, 123, CV_32F, cv::Scalar(0));
  // 10 x 10 object whose left 4 columns are left of the image.
  canvas(cv::Rect(41 - 4, 21 + 5, 10, 10)).setTo(1.0);
  const cv::Mat scene(21, 41, CV_32F, cv::Scalar(0));
  cv::Mat mask;
  const BopGroundTruthInfo info =
      ComputeGroundTruthInfo(scene, canvas, camera, &mask, nullptr, cv::Point(41, 21));
  EXPECT_EQ(info.px_count_all, 100);
  EXPECT_EQ(info.px_count_visib, 60);
  EXPECT_DOUBLE_EQ(info.visib_fract, 0.6);
  EXPECT_EQ(info.bbox_obj, (std::array<int, 4>{-4, 5, 9, 9}));
  EXPECT_EQ(info.bbox_visib, (std::array<int, 4>{0, 5, 5, 9}));
  EXPECT_EQ(cv::countNonZero(mask), 60);
  // The same object as its tight box only (what the renderer hands over): the frame's origin
  // lies inside the box, the box covers part of the frame, the rest of the frame has no object.
  const cv::Mat box(10, 10, CV_32F, cv::Scalar(1.0));
  cv::Mat box_mask;
  const BopGroundTruthInfo from_box =
      ComputeGroundTruthInfo(scene, box, camera, &box_mask, nullptr, cv::Point(4, -5));
  EXPECT_EQ(from_box.px_count_all, 100);
  EXPECT_EQ(from_box.px_count_visib, 60);
  EXPECT_EQ(from_box.bbox_obj, info.bbox_obj);
  EXPECT_EQ(from_box.bbox_visib, info.bbox_visib);
  EXPECT_EQ(cv::countNonZero(box_mask != mask), 0);
  // No silhouette at all: an empty render.
  EXPECT_EQ(ComputeGroundTruthInfo(scene, cv::Mat(), camera, nullptr, nullptr).px_count_all, 0);
}

}  // namespace
}  // namespace posebench
