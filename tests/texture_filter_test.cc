// What texture filtering changes for a SIFT recognizer (issue 18 item 1): the keypoints of a
// procedural object's label seen at 0.8 m and at 1.3 m, matched through the exact geometry. With
// mipmaps more of them repeat than with the bilinear lookup of the full texture, whose aliasing
// depends on the distance. The figures print.
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/camera.h"
#include "core/pose.h"
#include "sim/sensor/render_world.h"
#include "sim/sensor/sensor_model.h"
#include "sim/shapes/primitives.h"
#include "sim/shapes/procedural_objects.h"

namespace posebench::sim {
namespace {

struct View {
  std::vector<cv::KeyPoint> keypoints;
  RenderedFrame frame;
  Pose cam_from_object;
};

View Look(const RenderWorld& world, const Pose& cam_from_object, bool mipmaps) {
  RenderOptions options;
  options.lights.clear();
  options.ambient = 1.0;
  options.compute_object_renders = false;
  options.mipmaps = mipmaps;
  View view;
  view.cam_from_object = cam_from_object;
  view.frame = Render(world, cam_from_object.Inverse(), CameraIntrinsics::KinectV1(), IdealSensor(),
                      options, 1, 0);
  cv::Mat gray, mask = view.frame.instance_ids == 1;
  cv::erode(mask, mask, cv::Mat(), cv::Point(-1, -1), 3);
  cv::cvtColor(view.frame.color_exact_bgr, gray, cv::COLOR_BGR2GRAY);
  cv::SIFT::create()->detect(gray, view.keypoints, mask);
  return view;
}

// The share of `far`'s keypoints whose point on the object lands within tolerance_px of a
// keypoint of `near` (seen in both views: the object's points are all visible in both here).
double Repeatability(const View& far, const View& near, double tolerance_px) {
  const CameraIntrinsics k = CameraIntrinsics::KinectV1();
  int repeated = 0, counted = 0;
  for (const cv::KeyPoint& f : far.keypoints) {
    const float z = far.frame.depth_exact_m.at<float>(cvRound(f.pt.y), cvRound(f.pt.x));
    if (!(z > 0)) continue;
    const Eigen::Vector3d in_object =
        far.cam_from_object.Inverse() * k.Unproject(Eigen::Vector2d(f.pt.x, f.pt.y), z);
    const Eigen::Vector2d pixel = k.Project(near.cam_from_object * in_object);
    ++counted;
    for (const cv::KeyPoint& n : near.keypoints)
      if ((Eigen::Vector2d(n.pt.x, n.pt.y) - pixel).norm() <= tolerance_px) {
        ++repeated;
        break;
      }
  }
  return counted > 0 ? double(repeated) / counted : 0;
}

TEST(TextureFilterTest, SiftKeypointsRepeatAcrossDistanceWithMipmaps) {
  // The label of the project's first object on a 0.3 m quad, turned 30 deg from the camera.
  const cv::Mat label = MakeObjectMesh(MakeObjectSpec(0, 0), 1024).materials[0].base_color_bgr;
  RenderWorld world;
  world.AddObject(world.AddMesh(std::make_shared<const Mesh>(MakeQuadMesh(0.3f, 0.3f, label))),
                  Pose());
  world.Commit();
  auto facing = [](double distance_m) {
    return Pose(Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX())),
                Eigen::Vector3d(0, 0, distance_m)) *
           Pose(Eigen::Quaterniond(
                    Eigen::AngleAxisd(30 * std::numbers::pi / 180, Eigen::Vector3d::UnitY())),
                Eigen::Vector3d::Zero());
  };
  double repeat[2];
  for (int mipmaps = 0; mipmaps < 2; ++mipmaps) {
    const View near = Look(world, facing(0.8), mipmaps == 1);
    const View far = Look(world, facing(1.3), mipmaps == 1);
    repeat[mipmaps] = Repeatability(far, near, 1.5);
    std::printf(
        "%s: %zu SIFT keypoints at 0.8 m, %zu at 1.3 m, %.1f %% of those at 1.3 m "
        "repeat within 1.5 px at 0.8 m\n",
        mipmaps ? "mipmapped" : "bilinear ", near.keypoints.size(), far.keypoints.size(),
        100 * repeat[mipmaps]);
    ASSERT_GT(far.keypoints.size(), 20u);
  }
  EXPECT_GT(repeat[1], repeat[0]);
}

}  // namespace
}  // namespace posebench::sim
