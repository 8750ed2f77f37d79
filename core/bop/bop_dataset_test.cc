#include "core/bop/bop_dataset.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/io/mesh_io.h"
#include "tests/support/test_data.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::InputErrorOf;
using testing::MakeTexturedBox;
using testing::MaxAbsDifference;
using testing::RandomImage;

// ---------------------------------------------------------------------------------------------
// Fixtures.

CameraIntrinsics SmallCamera() {
  CameraIntrinsics camera;
  camera.fx = 30.25;
  camera.fy = 31.5;
  camera.cx = 15.5;
  camera.cy = 11.25;
  camera.width_px = 32;
  camera.height_px = 24;
  return camera;
}

BopFrame RandomFrame(std::mt19937_64& rng, int n_gt) {
  BopFrame frame;
  frame.rgbd.intrinsics = SmallCamera();
  const int rows = frame.rgbd.intrinsics.height_px, cols = frame.rgbd.intrinsics.width_px;
  frame.rgbd.color_bgr = RandomImage(rng, rows, cols, CV_8UC3);
  frame.rgbd.depth_m = cv::Mat(rows, cols, CV_32F);
  std::uniform_real_distribution<float> depth(0.3f, 3.0f);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      frame.rgbd.depth_m.at<float>(r, c) = unit(rng) < 0.1 ? 0.0f : depth(rng);
  frame.rgbd.cam_from_world = Pose::Random(rng, 2.0);
  std::uniform_int_distribution<int> count(0, 500);
  for (int i = 0; i < n_gt; ++i) {
    BopGroundTruth gt;
    gt.obj_id = 1 + i % 2;
    gt.cam_from_model = Pose(Pose::Random(rng, 0.3).rotation(),
                             Pose::Random(rng, 0.3).translation() + Eigen::Vector3d(0, 0, 1));
    frame.gt.push_back(gt);
    cv::Mat mask = RandomImage(rng, rows, cols, CV_8UC1) > 128;
    cv::Mat visib = RandomImage(rng, rows, cols, CV_8UC1) > 200;
    frame.masks.push_back(mask);
    frame.masks_visib.push_back(visib & mask);
    BopGroundTruthInfo info;
    info.bbox_obj = {count(rng) - 100, count(rng), count(rng), count(rng)};
    info.bbox_visib = {count(rng), count(rng), count(rng), count(rng)};
    info.px_count_all = count(rng) + 500;
    info.px_count_valid = count(rng);
    info.px_count_visib = count(rng);
    info.visib_fract = double(info.px_count_visib) / info.px_count_all;
    frame.gt_info.push_back(info);
  }
  return frame;
}

void ExpectFramesEqual(const BopFrame& written, const BopFrame& read) {
  EXPECT_EQ(read.im_id, written.im_id);
  EXPECT_EQ(read.rgbd.intrinsics, written.rgbd.intrinsics);
  ASSERT_EQ(read.rgbd.cam_from_world.has_value(), written.rgbd.cam_from_world.has_value());
  if (written.rgbd.cam_from_world) {
    EXPECT_TRUE(
        testing::PosesNear(*read.rgbd.cam_from_world, *written.rgbd.cam_from_world, 1e-6, 1e-6));
  }
  ASSERT_EQ(read.rgbd.color_bgr.size(), written.rgbd.color_bgr.size());
  EXPECT_EQ(read.rgbd.color_bgr.type(), CV_8UC3);
  EXPECT_EQ(MaxAbsDifference(read.rgbd.color_bgr, written.rgbd.color_bgr), 0.0);
  ASSERT_EQ(read.rgbd.depth_m.size(), written.rgbd.depth_m.size());
  ASSERT_EQ(read.rgbd.depth_m.type(), CV_32F);
  // 0.1 mm units: rounding moves a depth by at most 0.05 mm (plus float rounding).
  EXPECT_LE(MaxAbsDifference(read.rgbd.depth_m, written.rgbd.depth_m), 0.05e-3 + 1e-6);
  EXPECT_EQ(cv::countNonZero(read.rgbd.depth_m == 0), cv::countNonZero(written.rgbd.depth_m == 0));
  ASSERT_EQ(read.gt.size(), written.gt.size());
  ASSERT_EQ(read.masks.size(), written.masks.size());
  ASSERT_EQ(read.masks_visib.size(), written.masks_visib.size());
  ASSERT_EQ(read.gt_info.size(), written.gt_info.size());
  for (size_t i = 0; i < written.gt.size(); ++i) {
    EXPECT_EQ(read.gt[i].obj_id, written.gt[i].obj_id);
    EXPECT_TRUE(
        testing::PosesNear(read.gt[i].cam_from_model, written.gt[i].cam_from_model, 1e-6, 1e-6));
    EXPECT_EQ(MaxAbsDifference(read.masks[i], written.masks[i]), 0.0);
    EXPECT_EQ(MaxAbsDifference(read.masks_visib[i], written.masks_visib[i]), 0.0);
    EXPECT_EQ(read.gt_info[i], written.gt_info[i]);
  }
}

std::string ReplaceOnce(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// ---------------------------------------------------------------------------------------------
// Round trip.

TEST(BopDatasetTest, WrittenFramesReadBackEqual) {
  testing::TempDir dir;
  auto rng = testing::TestRng(1);
  std::vector<BopFrame> frames;
  {
    BopWriter writer(dir.path(), "test");
    writer.BeginScene(7);
    for (int i = 0; i < 3; ++i) {
      frames.push_back(RandomFrame(rng, i));  // 0, 1 and 2 instances
      frames.back().im_id = writer.AddFrame(frames.back());
      EXPECT_EQ(frames.back().im_id, i);
    }
    frames[1].rgbd.cam_from_world.reset();  // a frame without a camera pose
    frames[1].im_id = 10;
    EXPECT_EQ(writer.AddFrame(frames[1]), 10);
    writer.Flush();
  }
  BopReader reader(dir.path());
  EXPECT_EQ(reader.SceneIds("test"), std::vector<int>{7});
  EXPECT_TRUE(reader.SceneIds("val").empty());
  const BopScene scene = reader.ReadScene("test", 7);
  EXPECT_EQ(scene.ImageIds(), (std::vector<int>{0, 1, 2, 10}));
  for (int im_id : {0, 2}) ExpectFramesEqual(frames[im_id], reader.ReadFrame("test", scene, im_id));
  ExpectFramesEqual(frames[1], reader.ReadFrame("test", scene, 10));
  EXPECT_EQ(scene.cameras.at(0).depth_scale_mm, 0.1);

  // Only what was asked for is read.
  const BopFrame poses_only = reader.ReadFrame("test", scene, 2, {false, false, false});
  EXPECT_TRUE(poses_only.rgbd.color_bgr.empty() && poses_only.rgbd.depth_m.empty());
  EXPECT_TRUE(poses_only.masks.empty());
  EXPECT_EQ(poses_only.gt.size(), 2u);
  EXPECT_THROW(reader.ReadFrame("test", scene, 5), InputError);
}

TEST(BopDatasetTest, FilesFollowTheBopLayoutAndSaveJsonFormat) {
  testing::TempDir dir;
  auto rng = testing::TestRng(2);
  {
    BopWriter writer(dir.path(), "train_pbr");
    writer.BeginScene(3);
    BopFrame frame = RandomFrame(rng, 1);
    frame.rgbd.intrinsics = SmallCamera();
    frame.rgbd.intrinsics.fx = 525.0;
    frame.rgbd.cam_from_world = Pose();
    frame.gt[0].obj_id = 5;
    frame.gt[0].cam_from_model = Pose(Eigen::Quaterniond::Identity(), {0.001, -0.25, 1.5});
    frame.gt_info[0] = {{1, 2, 3, 4}, {-1, -1, -1, -1}, 100, 90, 0, 0.0};
    frame.im_id = 2;
    writer.AddFrame(frame);
    frame.im_id = 10;  // numeric, not lexicographic, order: "2" before "10"
    writer.AddFrame(frame);
  }
  const fs::path scene = dir.path() / "train_pbr" / "000003";
  for (const char* file :
       {"rgb/000002.png", "depth/000010.png", "mask/000002_000000.png",
        "mask_visib/000010_000000.png", "scene_camera.json", "scene_gt.json", "scene_gt_info.json"})
    EXPECT_TRUE(fs::exists(scene / file)) << file;
  EXPECT_TRUE(fs::exists(dir.path() / "camera.json"));
  // Depth is uint16 in 0.1 mm.
  const cv::Mat depth = cv::imread((scene / "depth" / "000002.png").string(), cv::IMREAD_ANYDEPTH);
  EXPECT_EQ(depth.type(), CV_16UC1);

  EXPECT_EQ(testing::ReadFile(scene / "scene_gt.json"),
            "{\n"
            "  \"2\": [{\"cam_R_m2c\": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "
            "\"cam_t_m2c\": [1.0, -250.0, 1500.0], \"obj_id\": 5}],\n"
            "  \"10\": [{\"cam_R_m2c\": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "
            "\"cam_t_m2c\": [1.0, -250.0, 1500.0], \"obj_id\": 5}]\n"
            "}");
  const std::string camera = testing::ReadFile(scene / "scene_camera.json");
  EXPECT_THAT(camera, HasSubstr("  \"2\": {\"cam_K\": [525.0, 0.0, 15.5, 0.0, 31.5, 11.25, 0.0, "
                                "0.0, 1.0], \"cam_R_w2c\": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, "
                                "0.0, 1.0], \"cam_t_w2c\": [0.0, 0.0, 0.0], \"depth_scale\": "
                                "0.1},\n"));
  EXPECT_THAT(testing::ReadFile(scene / "scene_gt_info.json"),
              HasSubstr("  \"10\": [{\"bbox_obj\": [1, 2, 3, 4], \"bbox_visib\": [-1, -1, -1, "
                        "-1], \"px_count_all\": 100, \"px_count_valid\": 90, \"px_count_visib\": "
                        "0, \"visib_fract\": 0.0}]\n}"));
  EXPECT_EQ(testing::ReadFile(dir.path() / "camera.json"),
            "{\n  \"cx\": 15.5,\n  \"cy\": 11.25,\n  \"depth_scale\": 0.1,\n  \"fx\": 525.0,\n"
            "  \"fy\": 31.5,\n  \"height\": 24,\n  \"width\": 32\n}");
  // No temporaries are left behind.
  for (const auto& entry : fs::recursive_directory_iterator(dir.path()))
    EXPECT_FALSE(IsAtomicTemporary(entry.path())) << entry.path();
}

TEST(BopDatasetTest, DepthBeyondTheUint16RangeIsWrittenAsNoDepth) {
  testing::TempDir dir;
  auto rng = testing::TestRng(3);
  BopFrame frame = RandomFrame(rng, 0);
  frame.rgbd.depth_m.at<float>(0, 0) = 6.5f;      // 65000 units: fits
  frame.rgbd.depth_m.at<float>(0, 1) = 7.0f;      // 70000 units: does not
  frame.rgbd.depth_m.at<float>(0, 2) = -1.0f;     // invalid
  frame.rgbd.depth_m.at<float>(0, 3) = 0.00004f;  // rounds to 0 units
  {
    BopWriter writer(dir.path(), "test");
    writer.BeginScene(0);
    writer.AddFrame(frame);
  }
  BopReader reader(dir.path());
  const BopFrame read = reader.ReadFrame("test", reader.ReadScene("test", 0), 0);
  EXPECT_NEAR(read.rgbd.depth_m.at<float>(0, 0), 6.5f, 1e-6);
  EXPECT_EQ(read.rgbd.depth_m.at<float>(0, 1), 0.0f);
  EXPECT_EQ(read.rgbd.depth_m.at<float>(0, 2), 0.0f);
  EXPECT_EQ(read.rgbd.depth_m.at<float>(0, 3), 0.0f);
}

// ---------------------------------------------------------------------------------------------
// Models.

TEST(BopDatasetTest, ModelIsRecentredInMillimetersWithItsTexture) {
  testing::TempDir dir;
  auto rng = testing::TestRng(4);
  const cv::Mat texture = RandomImage(rng, 8, 16, CV_8UC3);
  // Not centered, as YCB meshes are not.
  const Eigen::Vector3f min_m(0.01f, 0.02f, 0.0f), max_m(0.05f, 0.08f, 0.03f);
  const Mesh mesh = MakeTexturedBox(min_m, max_m, texture);
  BopSymmetries symmetries;
  // A half turn about the source's vertical line through the box center.
  const Eigen::Vector3d center_m = ((min_m + max_m) / 2).cast<double>();
  const Eigen::Quaterniond half_turn(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()));
  symmetries.discrete.push_back(Pose(half_turn, center_m - half_turn * center_m));
  symmetries.continuous.push_back({Eigen::Vector3d::UnitZ(), center_m});
  Pose model_from_source;
  {
    BopWriter writer(dir.path(), "test");
    model_from_source = writer.WriteModel(1, mesh, symmetries);
    EXPECT_TRUE(writer.ModelFromSource(1).has_value());
    EXPECT_FALSE(writer.ModelFromSource(2).has_value());
  }
  EXPECT_TRUE(testing::PosesNear(model_from_source, Pose(Eigen::Quaterniond::Identity(), -center_m),
                                 1e-12, 1e-9));
  EXPECT_TRUE(fs::exists(dir.path() / "models" / "obj_000001.ply"));
  EXPECT_TRUE(fs::exists(dir.path() / "models" / "obj_000001.png"));
  // The header bop_toolkit's load_ply parses.
  const std::string ply = testing::ReadFile(dir.path() / "models" / "obj_000001.ply");
  EXPECT_THAT(ply, HasSubstr("format binary_little_endian 1.0\ncomment TextureFile "
                             "obj_000001.png\n"));
  EXPECT_THAT(ply, HasSubstr("property float nx\n"));
  EXPECT_THAT(ply, HasSubstr("property float texture_u\nproperty float texture_v\n"));
  EXPECT_THAT(ply, HasSubstr("property list uchar int vertex_indices\nend_header\n"));

  BopReader reader(dir.path());
  const Mesh read = reader.ReadModel(1);
  ASSERT_EQ(read.positions_m.size(), mesh.positions_m.size());
  ASSERT_EQ(read.triangles, mesh.triangles);
  const Eigen::AlignedBox3f box = read.BoundingBox();
  EXPECT_LT(box.center().norm(), 1e-7);
  for (size_t i = 0; i < mesh.positions_m.size(); ++i) {
    EXPECT_LT((read.positions_m[i].cast<double>() -
               (model_from_source * mesh.positions_m[i].cast<double>()))
                  .norm(),
              1e-6);
    EXPECT_LT((read.normals[i] - mesh.normals[i]).norm(), 1e-6);
    EXPECT_LT((read.uvs[i] - mesh.uvs[i]).norm(), 1e-6) << i;
  }
  ASSERT_EQ(read.materials.size(), 1u);
  EXPECT_EQ(MaxAbsDifference(read.materials[0].base_color_bgr, texture), 0.0);
  EXPECT_TRUE(read.IsTextured());

  // models_info in the model frame, read back in meters.
  const auto infos = reader.ReadModelsInfo();
  ASSERT_EQ(infos.size(), 1u);
  const BopModelInfo& info = infos.at(1);
  const Eigen::Vector3d size_m = (max_m - min_m).cast<double>();
  EXPECT_LT((info.size_m - size_m).norm(), 1e-7);
  EXPECT_LT((info.min_m + size_m / 2).norm(), 1e-7);
  EXPECT_NEAR(info.diameter_m, size_m.norm(), 1e-7);
  ASSERT_EQ(info.symmetries.discrete.size(), 1u);
  // In the model frame the symmetry is a pure half turn about z through the origin (up to the
  // float rounding of the test's own center).
  EXPECT_TRUE(testing::PosesNear(info.symmetries.discrete[0],
                                 Pose(half_turn, Eigen::Vector3d::Zero()), 1e-9, 1e-8));
  ASSERT_EQ(info.symmetries.continuous.size(), 1u);
  EXPECT_LT(info.symmetries.continuous[0].offset_m.norm(), 1e-9);
  EXPECT_EQ(reader.ObjectIds(), std::vector<int>{1});

  // posebench.json records where the model came from and the offset.
  const auto sources = reader.ReadModelSources();
  ASSERT_EQ(sources.count(1), 1u);
  EXPECT_EQ(sources.at(1).source, "test/box.glb");
  EXPECT_TRUE(testing::PosesNear(sources.at(1).model_from_source, model_from_source, 1e-12, 1e-12));
}

TEST(BopDatasetTest, YcbModelIsRecentredAndKeepsItsTexture) {
  POSEBENCH_REQUIRE_SHARED_MESHES(meshes);
  const fs::path source = meshes / "ycb-005_tomato_soup_can" / "textured.obj";
  if (!fs::exists(source)) GTEST_SKIP() << source << " not found";
  const Mesh mesh = LoadMesh(source);
  testing::TempDir dir;
  Pose model_from_source;
  {
    BopWriter writer(dir.path(), "test");
    model_from_source = writer.WriteModel(5, mesh);
  }
  // YCB's can is not centered on its origin: the recentring is centimeters, not zero.
  EXPECT_GT(model_from_source.translation().norm(), 0.01);
  BopReader reader(dir.path());
  const Mesh read = reader.ReadModel(5);
  EXPECT_LT(read.BoundingBox().center().norm(), 1e-6);
  ASSERT_EQ(read.positions_m.size(), mesh.positions_m.size());
  for (size_t i = 0; i < mesh.positions_m.size(); i += 97)
    EXPECT_LT((read.positions_m[i].cast<double>() -
               model_from_source * mesh.positions_m[i].cast<double>())
                  .norm(),
              1e-6);
  ASSERT_TRUE(read.IsTextured());
  EXPECT_EQ(read.materials[0].base_color_bgr.size(), mesh.materials[0].base_color_bgr.size());
  const BopModelInfo info = reader.ReadModelsInfo().at(5);
  EXPECT_NEAR(info.diameter_m, mesh.DiameterM(), 1e-6);
  const Eigen::Vector3f size_m = mesh.BoundingBox().sizes();
  EXPECT_LT((info.size_m - size_m.cast<double>()).norm(), 1e-6);
}

TEST(BopDatasetTest, DiameterIsTheLargestVertexDistanceInMillimeters) {
  testing::TempDir dir;
  auto rng = testing::TestRng(5);
  Mesh mesh;
  std::normal_distribution<float> normal(0.0f, 0.05f);
  for (int i = 0; i < 300; ++i) {
    mesh.positions_m.emplace_back(normal(rng) + 0.2f, 2 * normal(rng), normal(rng) - 0.1f);
    mesh.normals.push_back(Eigen::Vector3f::UnitZ());
    mesh.vertex_colors.emplace_back(0.5f, 0.25f, 1.0f);
  }
  for (std::uint32_t i = 0; i + 2 < 300; i += 3) mesh.triangles.push_back({i, i + 1, i + 2});
  mesh.triangle_materials.assign(mesh.triangles.size(), 0);
  mesh.materials.push_back(Material{});
  mesh.materials[0].base_color_factor = Eigen::Vector4f(1.0f, 1.0f, 0.5f, 1.0f);
  {
    BopWriter writer(dir.path(), "test");
    writer.WriteModel(12, mesh);
  }
  BopReader reader(dir.path());
  const Mesh read = reader.ReadModel(12);
  EXPECT_FALSE(fs::exists(dir.path() / "models" / "obj_000012.png"));
  // calc_pts_diameter over the points as load_ply reads them (float mm).
  double brute_mm = 0;
  for (const auto& a : read.positions_m)
    for (const auto& b : read.positions_m)
      brute_mm = std::max(brute_mm, ((a - b).cast<double>() * 1000).norm());
  EXPECT_NEAR(reader.ReadModelsInfo().at(12).diameter_m * 1000, brute_mm, 1e-4);
  // Untextured: vertex colors times the base color factor.
  ASSERT_EQ(read.vertex_colors.size(), 300u);
  EXPECT_NEAR(read.vertex_colors[0].x(), 128 / 255.0, 1e-6);
  EXPECT_NEAR(read.vertex_colors[0].y(), 64 / 255.0, 1e-6);
  EXPECT_NEAR(read.vertex_colors[0].z(), 128 / 255.0, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Interruption and resume.

// Resuming keeps the recorded JSON entries as they are: an interrupted and resumed scene ends
// with the bytes of one written in one go (poses parsed back and written again would not).
TEST(BopDatasetTest, ResumedSceneEndsWithTheBytesOfAnUninterruptedOne) {
  testing::TempDir once, resumed;
  auto rng = testing::TestRng(11);
  std::vector<BopFrame> frames;
  for (int i = 0; i < 4; ++i) frames.push_back(RandomFrame(rng, 2));
  {
    BopWriter writer(once.path(), "test");
    writer.BeginScene(3);
    for (const BopFrame& frame : frames) writer.AddFrame(frame);
  }
  {
    BopWriter writer(resumed.path(), "test");
    writer.BeginScene(3);
    for (int i = 0; i < 2; ++i) writer.AddFrame(frames[i]);
  }
  {
    BopWriter writer(resumed.path(), "test");
    writer.BeginScene(3);
    ASSERT_EQ(writer.NextImageId(), 2);
    for (int i = 2; i < 4; ++i) writer.AddFrame(frames[i]);
  }
  for (const char* name : {"scene_camera.json", "scene_gt.json", "scene_gt_info.json"}) {
    const std::string a = testing::ReadFile(once.path() / "test" / "000003" / name);
    const std::string b = testing::ReadFile(resumed.path() / "test" / "000003" / name);
    EXPECT_TRUE(a == b) << name << " differs after resuming";
  }
}

TEST(BopDatasetTest, InterruptedWriteLeavesTheFlushedFramesAndResumeContinues) {
  testing::TempDir dir;
  testing::TempDir snapshot;
  auto rng = testing::TestRng(7);
  std::vector<BopFrame> frames;
  BopWriterOptions options;
  options.frames_per_flush = 2;
  {
    BopWriter writer(dir.path(), "test", options);
    writer.BeginScene(1);
    for (int i = 0; i < 3; ++i) {
      frames.push_back(RandomFrame(rng, 2));
      frames.back().im_id = writer.AddFrame(frames.back());
    }
    // What a kill now leaves: the batch of 2 flushed, frame 2's images written but unclaimed.
    fs::copy(dir.path(), snapshot.path(), fs::copy_options::recursive);
    // The live dataset reads as the flushed frames too.
    BopReader live(dir.path());
    EXPECT_EQ(live.ReadScene("test", 1).ImageIds(), (std::vector<int>{0, 1}));
  }
  const fs::path scene_dir = snapshot.path() / "test" / "000001";
  EXPECT_TRUE(fs::exists(scene_dir / "rgb" / "000002.png"));
  {
    BopReader reader(snapshot.path());
    const BopScene scene = reader.ReadScene("test", 1);
    ASSERT_EQ(scene.ImageIds(), (std::vector<int>{0, 1}));
    for (int im_id : {0, 1})
      ExpectFramesEqual(frames[im_id], reader.ReadFrame("test", scene, im_id));
  }
  // A leftover temporary of a killed write, to be cleaned up on resume.
  testing::WriteFile(
      scene_dir / "rgb" / (".000002.png.999999999.0" + std::string(kAtomicTemporarySuffix)),
      "partial");
  {
    BopWriter writer(snapshot.path(), "test", options);
    writer.BeginScene(1);
    EXPECT_EQ(writer.NextImageId(), 2);
    EXPECT_EQ(writer.FrameCount(), 2);
    // Unclaimed images of the killed run are gone.
    EXPECT_FALSE(fs::exists(scene_dir / "rgb" / "000002.png"));
    EXPECT_FALSE(fs::exists(scene_dir / "mask" / "000002_000001.png"));
    EXPECT_EQ(RemoveAtomicTemporaries(scene_dir / "rgb"), 0);
    BopFrame next = RandomFrame(rng, 1);
    next.im_id = writer.AddFrame(next);
    EXPECT_EQ(next.im_id, 2);
    frames[2] = next;
  }
  BopReader reader(snapshot.path());
  const BopScene scene = reader.ReadScene("test", 1);
  ASSERT_EQ(scene.ImageIds(), (std::vector<int>{0, 1, 2}));
  for (int im_id : {0, 1, 2})
    ExpectFramesEqual(frames[im_id], reader.ReadFrame("test", scene, im_id));
  EXPECT_FALSE(fs::exists(scene_dir / "mask" / "000002_000001.png"));
}

TEST(BopDatasetTest, ResumeContinuesNumberingAndKeepsModels) {
  testing::TempDir dir;
  auto rng = testing::TestRng(8);
  const Mesh box = MakeTexturedBox({0, 0, 0}, {0.1f, 0.2f, 0.3f}, RandomImage(rng, 4, 4, CV_8UC3));
  {
    BopWriter writer(dir.path(), "test");
    writer.WriteModel(1, box);
    writer.SetPosebenchField("seed", "42");
    writer.BeginScene(0);
    for (int i = 0; i < 3; ++i) writer.AddFrame(RandomFrame(rng, 1));
    writer.BeginScene(1);  // flushes scene 0
    writer.AddFrame(RandomFrame(rng, 1));
  }
  {
    BopWriter writer(dir.path(), "test");
    EXPECT_TRUE(writer.ModelFromSource(1).has_value());  // from posebench.json
    writer.WriteModel(2, box);
    writer.BeginScene(0);
    EXPECT_EQ(writer.NextImageId(), 3);
    EXPECT_EQ(writer.AddFrame(RandomFrame(rng, 1)), 3);
  }
  BopReader reader(dir.path());
  EXPECT_EQ(reader.SceneIds("test"), (std::vector<int>{0, 1}));
  EXPECT_EQ(reader.ReadScene("test", 0).ImageIds(), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(reader.ReadScene("test", 1).ImageIds(), (std::vector<int>{0}));
  EXPECT_EQ(reader.ObjectIds(), (std::vector<int>{1, 2}));
  EXPECT_EQ(reader.ReadModelSources().size(), 2u);
  EXPECT_THAT(reader.ReadPosebenchJson(), HasSubstr("\"seed\": 42"));
}

TEST(BopDatasetTest, ExtraGroundTruthOfAnInterruptedFlushIsIgnored) {
  testing::TempDir dir;
  auto rng = testing::TestRng(9);
  {
    BopWriter writer(dir.path(), "test");
    writer.BeginScene(0);
    for (int i = 0; i < 2; ++i) writer.AddFrame(RandomFrame(rng, 1));
  }
  // A kill between the renames: scene_gt.json already has a frame scene_camera.json lacks.
  const fs::path scene_dir = dir.path() / "test" / "000000";
  std::string gt = testing::ReadFile(scene_dir / "scene_gt.json");
  const size_t line = gt.find("  \"1\": ");
  const std::string entry = gt.substr(line + 7, gt.rfind('\n') - line - 7);
  gt = gt.substr(0, gt.rfind('\n')) + ",\n  \"2\": " + entry + "\n}";
  testing::WriteFile(scene_dir / "scene_gt.json", gt);
  EXPECT_EQ(BopReader(dir.path()).ReadScene("test", 0).ImageIds(), (std::vector<int>{0, 1}));
  {
    BopWriter writer(dir.path(), "test");
    writer.BeginScene(0);
    EXPECT_EQ(writer.NextImageId(), 2);
  }
  EXPECT_THAT(testing::ReadFile(scene_dir / "scene_gt.json"), ::testing::Not(HasSubstr("\"2\"")));
}

// ---------------------------------------------------------------------------------------------
// Bad input.

TEST(BopDatasetTest, MalformedFilesGiveInputErrorsNamingFileAndKey) {
  testing::TempDir dir;
  auto rng = testing::TestRng(10);
  {
    BopWriter writer(dir.path(), "test");
    writer.WriteModel(
        1, MakeTexturedBox({0, 0, 0}, {0.1f, 0.1f, 0.1f}, RandomImage(rng, 4, 4, CV_8UC3)));
    writer.BeginScene(0);
    writer.AddFrame(RandomFrame(rng, 1));
  }
  const fs::path scene_dir = dir.path() / "test" / "000000";
  const fs::path gt_path = scene_dir / "scene_gt.json";
  const std::string gt = testing::ReadFile(gt_path);
  BopReader reader(dir.path());

  // A rotation with 8 numbers.
  const size_t r = gt.find("\"cam_R_m2c\": [") + 14;
  const size_t comma = gt.find(", ", r);
  testing::WriteFile(gt_path, gt.substr(0, r) + gt.substr(comma + 2));
  std::string message = InputErrorOf([&] { reader.ReadScene("test", 0); });
  EXPECT_THAT(message, HasSubstr("scene_gt.json: key '0'[0].cam_R_m2c: expected 9 numbers"));

  // Not JSON at all.
  testing::WriteFile(gt_path, "{\n  \"0\": [{\"obj_id\": 1,");
  message = InputErrorOf([&] { reader.ReadScene("test", 0); });
  EXPECT_THAT(message, HasSubstr("scene_gt.json: not valid JSON"));

  // A missing key and a non-numeric id.
  testing::WriteFile(gt_path, ReplaceOnce(gt, "\"obj_id\"", "\"object\""));
  EXPECT_THAT(InputErrorOf([&] { reader.ReadScene("test", 0); }),
              HasSubstr("scene_gt.json: key '0'[0]: missing key 'obj_id'"));
  testing::WriteFile(gt_path, ReplaceOnce(gt, "\"0\":", "\"zero\":"));
  EXPECT_THAT(InputErrorOf([&] { reader.ReadScene("test", 0); }),
              HasSubstr("scene_gt.json: key 'zero': expected an integer id"));
  // Not a rotation.
  const size_t open = gt.find("\"cam_R_m2c\": [") + 14;
  const size_t close = gt.find(']', open);
  testing::WriteFile(gt_path, gt.substr(0, open) + "2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0" +
                                  gt.substr(close));
  EXPECT_THAT(InputErrorOf([&] { reader.ReadScene("test", 0); }),
              HasSubstr("scene_gt.json: key '0'[0].cam_R_m2c: not a rotation matrix"));
  // A translation beyond kMaxPlausibleDistanceM (the ray caster aborted on such poses).
  const size_t t_open = gt.find("\"cam_t_m2c\": [") + 14;
  testing::WriteFile(gt_path,
                     gt.substr(0, t_open) + "0.0, 0.0, 1e22" + gt.substr(gt.find(']', t_open)));
  EXPECT_THAT(InputErrorOf([&] { reader.ReadScene("test", 0); }),
              HasSubstr("scene_gt.json: key '0'[0].cam_t_m2c: lies 1e+19 m from the origin, "
                        "beyond the plausible 100000 m (the file is in mm)"));
  testing::WriteFile(gt_path, gt);
  EXPECT_NO_THROW(reader.ReadScene("test", 0));

  // scene_camera.json missing.
  fs::rename(scene_dir / "scene_camera.json", scene_dir / "moved.json");
  EXPECT_THAT(InputErrorOf([&] { reader.ReadScene("test", 0); }),
              HasSubstr("scene_camera.json: missing"));
  fs::rename(scene_dir / "moved.json", scene_dir / "scene_camera.json");

  // models_info.json with a string diameter; a PLY that ends early.
  const fs::path info_path = dir.path() / "models" / "models_info.json";
  testing::WriteFile(info_path, "{\n  \"1\": {\"diameter\": \"big\"}\n}");
  EXPECT_THAT(InputErrorOf([&] { reader.ReadModelsInfo(); }),
              HasSubstr("models_info.json: key '1'.diameter: expected a number"));
  const fs::path ply_path = dir.path() / "models" / "obj_000001.ply";
  const std::string ply = testing::ReadFile(ply_path);
  testing::WriteFile(ply_path, ply.substr(0, ply.size() - 5));
  EXPECT_THAT(InputErrorOf([&] { reader.ReadModel(1); }),
              HasSubstr("obj_000001.ply: face 11: the file ends early"));
  EXPECT_THAT(InputErrorOf([&] { reader.ReadModel(2); }), HasSubstr("obj_000002.ply: missing"));

  // An existing dataset with a broken models_info.json cannot be extended.
  EXPECT_THROW(BopWriter(dir.path(), "test"), InputError);
  EXPECT_THROW(BopReader(dir.path() / "nope"), InputError);
}

TEST(BopDatasetTest, BrokenPreconditionsAreCheckErrors) {
  testing::TempDir dir;
  auto rng = testing::TestRng(11);
  BopWriter writer(dir.path(), "test");
  EXPECT_THROW(writer.AddFrame(RandomFrame(rng, 1)), CheckError);  // no scene
  writer.BeginScene(0);
  BopFrame frame = RandomFrame(rng, 2);
  frame.gt_info.pop_back();
  EXPECT_THROW(writer.AddFrame(frame), CheckError);
  frame = RandomFrame(rng, 1);
  frame.im_id = 4;
  writer.AddFrame(frame);
  EXPECT_THROW(writer.AddFrame(frame), CheckError);  // id taken
  frame.im_id = -1;
  frame.rgbd.depth_m = cv::Mat(3, 3, CV_32F);
  EXPECT_THROW(writer.AddFrame(frame), CheckError);
  BopWriterOptions options;
  options.frames_per_flush = 0;
  EXPECT_THROW(BopWriter(dir.path(), "test", options), InputError);
}

}  // namespace
}  // namespace posebench
