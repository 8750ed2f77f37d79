#include "pipelines/datagen/scene_generator.h"

#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/json_field.h"
#include "core/util.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {

namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// A small, fast scene: 5 instances of 4 objects (one repeated), 2 cameras at 160x120.
std::string SmallScene(
    const std::string& sensor =
        R"({"profile": "kinect_v1", "width_px": 160, "height_px": 120, "fx": 131.25, "fy": 131.25})") {
  return R"({
    "seed": 7,
    "objects": [{"name": "obj_01_box"}, {"name": "obj_02_can", "count": 2},
                {"name": "obj_05_mug"}, {"name": "obj_04_jar"}],
    "support": {"table": {"size_m": [1.0, 0.8], "texture": "checker"}},
    "drop": {"region_m": [[-0.12, -0.1], [0.12, 0.1]], "height_m": [0.03, 0.2]},
    "camera": {"orbit": {"elevations_deg": [45], "azimuths_deg": [0, 180], "distance_m": 0.8}},
    "sensor": )" +
         sensor + "}";
}

SceneGenerationOptions Options(const fs::path& config, const fs::path& out, int scenes) {
  SceneGenerationOptions options;
  options.config_path = config;
  options.out_dir = out;
  options.scenes = scenes;
  options.quiet = true;
  return options;
}

TEST(SceneGeneratorTest, WritesABopDatasetWhoseFramesAreConsistent) {
  TempDir dir;
  testing::WriteFile(dir / "scene.json", SmallScene());
  const auto summary = GenerateScenes(Options(dir / "scene.json", dir / "out", 2), nullptr);
  ASSERT_EQ(summary.arrangements.size(), 2u);
  EXPECT_EQ(summary.frames_written, 4);

  const BopReader reader(dir / "out");
  EXPECT_EQ(reader.ObjectIds(), (std::vector<int>{1, 2, 3, 4}));
  EXPECT_EQ(reader.SceneIds("test"), (std::vector<int>{0, 1}));
  const auto models = reader.ReadModelsInfo();
  for (int scene_id : {0, 1}) {
    const BopScene scene = reader.ReadScene("test", scene_id);
    ASSERT_EQ(scene.ImageIds().size(), 2u);
    for (int im_id : scene.ImageIds()) {
      const BopFrame frame = reader.ReadFrame("test", scene, im_id);
      ASSERT_EQ(frame.gt.size(), 5u);  // one entry per instance, the repeated can twice
      std::multiset<int> ids;
      for (const auto& gt : frame.gt) ids.insert(gt.obj_id);
      EXPECT_EQ(ids.count(2), 2u);
      for (size_t g = 0; g < frame.gt.size(); ++g) {
        const auto& info = frame.gt_info[g];
        EXPECT_GE(info.visib_fract, 0.0);
        EXPECT_LE(info.visib_fract, 1.0);
        EXPECT_LE(info.px_count_visib, info.px_count_all);
        // The model center projects inside the full silhouette's box (objects are in view).
        // BOP leaves both boxes at -1 for an object hidden entirely, as calc_gt_info.py does.
        const Eigen::Vector3d center_in_cam = frame.gt[g].cam_from_model * Eigen::Vector3d::Zero();
        EXPECT_GT(center_in_cam.z(), 0.3);
        if (info.px_count_visib > 0) {
          const Eigen::Vector2d uv = frame.rgbd.intrinsics.Project(center_in_cam);
          EXPECT_GE(uv.x(), info.bbox_obj[0] - 2);
          EXPECT_LE(uv.x(), info.bbox_obj[0] + info.bbox_obj[2] + 2);
        }
      }
    }
  }
  // Settled: every object rests above the table (its model-frame bounding box does not sink
  // below z = 0 by more than 1 mm) and the recorded penetration is small.
  for (int scene_id : {0, 1}) {
    const std::string name = Id06(scene_id) + ".json";
    const auto extras = ParseJsonFile(dir / "out" / "posebench_scenes" / name);
    EXPECT_LE(extras["max_penetration_mm"].get<double>(), 2.0);
    for (const auto& object : extras["objects"]) {
      const auto& info = models.at(object["obj_id"].get<int>());
      const auto t = object["world_from_model"]["t_m"];
      const auto r = object["world_from_model"]["R"];
      Eigen::Matrix3d rotation;
      for (int i = 0; i < 9; ++i) rotation(i / 3, i % 3) = r[i].get<double>();
      double lowest = 1e9;
      for (int corner = 0; corner < 8; ++corner) {
        Eigen::Vector3d p_in_model;
        for (int a = 0; a < 3; ++a)
          p_in_model[a] = info.min_m[a] + ((corner >> a) & 1) * info.size_m[a];
        lowest = std::min(lowest, (rotation * p_in_model).z() + t[2].get<double>());
      }
      // The box corner can be lower than the mesh's lowest point only for a tilted object, so
      // this bound is loose on purpose; the exact support check is in the physics tests.
      EXPECT_GT(lowest, -0.05) << object.dump();
    }
  }
}

// Issue 4's "done when": the shipped tabletop_clutter.json, 3 arrangements, every one passes the
// physics checks on the written files: no model vertex more than 1 mm below the table top
// (z = 0), no contact deeper than 2 mm, and the rest confirmed (1 s more: under 1 mm and 1 deg).
TEST(SceneGeneratorTest, ShippedTabletopClutterPassesThePhysicsChecks) {
  TempDir dir;
  auto options = Options(testing::SourceDir() / "scenes" / "tabletop_clutter.json", dir / "out", 3);
  const auto summary = GenerateScenes(options, nullptr);
  ASSERT_EQ(summary.arrangements.size(), 3u);
  const BopReader reader(dir / "out");
  std::map<int, Mesh> models;
  for (int obj_id : reader.ObjectIds()) models.emplace(obj_id, reader.ReadModel(obj_id));
  for (int scene_id : {0, 1, 2}) {
    const std::string name = Id06(scene_id) + ".json";
    const auto extras = ParseJsonFile(dir / "out" / "posebench_scenes" / name);
    ASSERT_TRUE(extras["settled"].get<bool>()) << extras.dump();
    EXPECT_LT(extras["max_penetration_mm"].get<double>(), 2.0) << name;
    const auto& confirmation = extras["rest_confirmation"];
    EXPECT_LE(confirmation["max_translation_mm"].get<double>(), 1.0) << name;
    EXPECT_LE(confirmation["max_rotation_deg"].get<double>(), 1.0) << name;
    ASSERT_EQ(extras["objects"].size(), 14u);
    for (const auto& object : extras["objects"]) {
      const auto r = object["world_from_model"]["R"];
      const auto t = object["world_from_model"]["t_m"];
      Eigen::Matrix3d rotation;
      for (int i = 0; i < 9; ++i) rotation(i / 3, i % 3) = r[i].get<double>();
      double lowest_m = 1e9;
      for (const auto& p : models.at(object["obj_id"].get<int>()).positions_m)
        lowest_m = std::min(lowest_m, (rotation * p.cast<double>()).z() + t[2].get<double>());
      EXPECT_GT(lowest_m, -0.001) << name << " " << object["name"];
    }
  }
}

TEST(SceneGeneratorTest, TwoShardsWriteExactlyTheFilesOfOneRun) {
  TempDir dir;
  testing::WriteFile(dir / "scene.json", SmallScene());
  GenerateScenes(Options(dir / "scene.json", dir / "single", 3), nullptr);
  for (int shard = 0; shard < 2; ++shard) {
    auto options = Options(dir / "scene.json", dir / "sharded", 3);
    options.shard_index = shard;
    options.shard_count = 2;
    options.threads = shard + 1;  // and the thread count does not matter either
    GenerateScenes(options, nullptr);
  }
  const auto single = ReadTreeContents(dir / "single");
  const auto sharded = ReadTreeContents(dir / "sharded");
  ASSERT_EQ(single.size(), sharded.size());
  for (const auto& [name, bytes] : single) {
    ASSERT_TRUE(sharded.count(name)) << name;
    EXPECT_TRUE(sharded.at(name) == bytes) << name << " differs";
  }
  EXPECT_GT(single.size(), 30u);
}

TEST(SceneGeneratorTest, ARerunSkipsFinishedArrangementsAndOtherFoldersAreRefused) {
  TempDir dir;
  testing::WriteFile(dir / "scene.json", SmallScene());
  GenerateScenes(Options(dir / "scene.json", dir / "out", 1), nullptr);
  const auto before = ReadTreeContents(dir / "out");
  const auto again = GenerateScenes(Options(dir / "scene.json", dir / "out", 1), nullptr);
  EXPECT_TRUE(again.arrangements.empty());
  EXPECT_EQ(ReadTreeContents(dir / "out"), before);

  // Other settings into the same folder: refused, nothing touched.
  auto other = Options(dir / "scene.json", dir / "out", 1);
  other.seed = 99;
  EXPECT_THROW(GenerateScenes(other, nullptr), InputError);
  EXPECT_EQ(ReadTreeContents(dir / "out"), before);
  other.overwrite = true;
  EXPECT_NO_THROW(GenerateScenes(other, nullptr));
}

TEST(SceneGeneratorTest, RestConfirmationIsRecorded) {
  TempDir dir;
  testing::WriteFile(dir / "scene.json", SmallScene());
  std::ostringstream log;
  const auto summary = GenerateScenes(Options(dir / "scene.json", dir / "out", 1), &log);
  ASSERT_EQ(summary.arrangements.size(), 1u);
  EXPECT_NE(log.str().find("rest confirmed over 1.00 s more: objects moved at most "),
            std::string::npos)
      << log.str();
  const auto extras = ParseJsonFile(dir / "out" / "posebench_scenes" / "000000.json");
  ASSERT_TRUE(extras.contains("rest_confirmation")) << extras.dump();
  const auto& confirmation = extras["rest_confirmation"];
  ASSERT_TRUE(confirmation.is_object()) << extras.dump();
  EXPECT_EQ(confirmation["time_s"].get<double>(), 1.0);
  EXPECT_NEAR(confirmation["max_translation_mm"].get<double>(),
              summary.arrangements[0].rest_confirm_translation_m * 1000, 1e-9);
  EXPECT_LE(confirmation["max_translation_mm"].get<double>(), 1.0);
  EXPECT_LE(confirmation["max_rotation_deg"].get<double>(), 1.0);
  EXPECT_EQ(confirmation["failed_before"].get<int>(), summary.arrangements[0].failed_confirmations);
}

TEST(SceneGeneratorTest, BadOptions) {
  SceneGenerationOptions options;
  options.config_path = "x.json";
  options.out_dir = "out";
  options.scenes = 0;
  EXPECT_THROW(options.Check(), InputError);
  options.scenes = 1;
  EXPECT_THROW(ParseShard("2/2", options), InputError);
  EXPECT_THROW(ParseShard("1", options), InputError);
  EXPECT_THROW(ParseShard("a/b", options), InputError);
  ParseShard("1/4", options);
  EXPECT_EQ(options.shard_index, 1);
  EXPECT_EQ(options.shard_count, 4);
}

}  // namespace
}  // namespace posebench::pipelines
