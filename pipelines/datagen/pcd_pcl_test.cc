// The turntable's --write-clouds PCD files, read by PCL itself (pcl::io::loadPCDFile): the
// format promise to PCL users. Linked only here; posebench writes PCD without PCL.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "core/bop/bop_dataset.h"
#include "core/util.h"
#include "pipelines/datagen/turntable.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {
namespace {

namespace fs = std::filesystem;

TEST(PcdPclTest, TurntableCloudsLoadInPclWithTheFramesPointsColorsAndNormals) {
  testing::TempDir dir;
  TurntableOptions options;
  options.mesh_paths = {testing::SourceDir() / "meshes" / "obj_02_can.glb"};
  options.out_dir = dir / "out";
  options.elevations_deg = {45};
  options.frames_per_rev = 2;
  options.sensor = "kinect_v1";
  options.intrinsics = CameraIntrinsics{131.25, 131.25, 79.5, 59.5, 160, 120};
  options.write_clouds = true;
  options.quiet = true;
  RunTurntable(options, nullptr);
  // The same frames with the ideal sensor: where the exact render has a surface.
  TurntableOptions exact = options;
  exact.out_dir = dir / "exact";
  exact.sensor = "ideal";
  exact.write_clouds = false;
  RunTurntable(exact, nullptr);

  const BopReader reader(options.out_dir), exact_reader(exact.out_dir);
  const BopScene scene = reader.ReadScene("train", 1);
  const BopScene exact_scene = exact_reader.ReadScene("train", 1);
  int unknown_normals = 0, checked = 0;
  for (int im_id : scene.ImageIds()) {
    const cv::Mat exact_depth_m = exact_reader.ReadFrame("train", exact_scene, im_id).rgbd.depth_m;
    const auto frame_exact_hit = [&](int, int u, int v) {
      return exact_depth_m.at<float>(v, u) > 0;
    };
    const std::string name = Id06(im_id) + ".pcd";
    const fs::path pcd = reader.SceneDir("train", 1) / "cloud" / name;
    pcl::PointCloud<pcl::PointXYZRGBNormal> cloud;
    ASSERT_EQ(pcl::io::loadPCDFile(pcd.string(), cloud), 0) << pcd;
    const BopFrame frame = reader.ReadFrame("train", scene, im_id);
    // One point per pixel with depth, in row-major order, in the camera frame (meters).
    std::size_t i = 0;
    for (int v = 0; v < frame.rgbd.depth_m.rows; ++v) {
      for (int u = 0; u < frame.rgbd.depth_m.cols; ++u) {
        const float z = frame.rgbd.depth_m.at<float>(v, u);
        if (!(z > 0)) continue;
        ASSERT_LT(i, cloud.size());
        const pcl::PointXYZRGBNormal& p = cloud[i++];
        // The depth PNG holds 0.1 mm units; the cloud the exact float depth.
        EXPECT_NEAR(p.z, z, 1e-4);
        const Eigen::Vector3d expected =
            frame.rgbd.intrinsics.Unproject(Eigen::Vector2d(u, v), p.z);
        EXPECT_NEAR(p.x, expected.x(), 1e-6);
        EXPECT_NEAR(p.y, expected.y(), 1e-6);
        const cv::Vec3b bgr = frame.rgbd.color_bgr.at<cv::Vec3b>(v, u);
        EXPECT_EQ(p.b, bgr[0]);
        EXPECT_EQ(p.g, bgr[1]);
        EXPECT_EQ(p.r, bgr[2]);
        // The exact surface's normal at the pixel: unit length, facing the camera (normals are
        // turned toward it); NaN where the exact render has no surface (lateral noise moved a
        // sample there from a neighbour).
        const Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z);
        const bool exact_surface = frame_exact_hit(im_id, u, v);
        if (exact_surface) {
          EXPECT_NEAR(n.norm(), 1.0f, 1e-4);
          EXPECT_LT(n.dot(Eigen::Vector3f(p.x, p.y, p.z)), 0.0f);
        } else {
          EXPECT_TRUE(std::isnan(n.x()) && std::isnan(n.y()) && std::isnan(n.z()));
          ++unknown_normals;
        }
        ++checked;
      }
    }
    EXPECT_EQ(i, cloud.size());
    EXPECT_EQ(cloud.height, 1u);
  }
  EXPECT_GT(checked, 2000);
  // Only silhouette borders lose their normal.
  EXPECT_LT(unknown_normals, checked / 10);
  std::printf("%d points, %d with an unknown normal\n", checked, unknown_normals);
}

}  // namespace
}  // namespace posebench::pipelines
