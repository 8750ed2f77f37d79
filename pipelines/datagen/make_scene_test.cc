#include "pipelines/datagen/make_scene.h"

#include <gtest/gtest.h>

#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "pipelines/datagen/scene_generator.h"
#include "sim/scene/scene_file.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {

using sim::LoadSceneConfig;
using sim::SceneConfig;
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

fs::path Mesh(const std::string& name) { return testing::SourceDir() / "meshes" / (name + ".glb"); }

TEST(MakeSceneTest, SpreadsTheCountAndWritesAValidSceneFile) {
  TempDir dir;
  MakeSceneOptions options;
  options.meshes = {Mesh("obj_01_box"), Mesh("obj_02_can"), Mesh("obj_05_mug")};
  options.count = 7;
  options.out = dir / "scenes" / "mine.json";
  fs::create_directories(dir / "scenes");
  MakeScene(options, nullptr);
  const SceneConfig config = LoadSceneConfig(options.out);
  ASSERT_EQ(config.objects.size(), 3u);
  EXPECT_EQ(config.objects[0].count, 3);
  EXPECT_EQ(config.objects[1].count, 2);
  EXPECT_EQ(config.objects[2].count, 2);
  for (const auto& object : config.objects) {
    EXPECT_GT(object.mass_kg, 0.01);
    EXPECT_LT(object.mass_kg, 5.0);
  }
  // A can of ~6.7 x 6.7 x 12.4 cm at 400 kg/m^3 weighs about 0.4 * 0.17 kg.
  EXPECT_NEAR(config.objects[1].mass_kg, 400 * M_PI * 0.0333 * 0.0333 * 0.1235, 0.03);

  options.bin = true;
  options.overwrite = true;
  options.count = 20;
  MakeScene(options, nullptr);
  const SceneConfig bin = LoadSceneConfig(options.out);
  EXPECT_TRUE(bin.bin.has_value());
  EXPECT_EQ(bin.TotalInstances(), 20);
}

TEST(MakeSceneTest, BadInputWritesNothing) {
  TempDir dir;
  MakeSceneOptions options;
  options.meshes = {Mesh("obj_01_box"), Mesh("obj_02_can")};
  options.out = dir / "s.json";
  options.count = 1;
  EXPECT_THROW(MakeScene(options, nullptr), InputError);
  options.count = 0;
  options.density_kg_m3 = -3;
  EXPECT_THROW(MakeScene(options, nullptr), InputError);
  options.density_kg_m3 = 400;
  options.meshes.push_back(dir / "missing.obj");
  try {
    MakeScene(options, nullptr);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.obj"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
  options.meshes.pop_back();
  testing::WriteFile(options.out, "{}");
  EXPECT_THROW(MakeScene(options, nullptr), InputError);  // exists, no --overwrite
  EXPECT_EQ(testing::ReadFile(options.out), "{}");
}

TEST(MakeSceneTest, SharedMeshesBecomeASceneThatGenerates) {
  POSEBENCH_REQUIRE_SHARED_MESHES(shared);
  TempDir dir;
  MakeSceneOptions options;
  options.meshes = {shared / "ycb-005_tomato_soup_can" / "textured.obj",
                    shared / "ycb-010_potted_meat_can" / "textured.obj"};
  options.count = 3;
  options.out = dir / "ycb.json";
  MakeScene(options, nullptr);
  const SceneConfig config = LoadSceneConfig(options.out);
  // Both files are textured.obj: the folder names them apart.
  EXPECT_EQ(config.objects[0].name, "ycb-005_tomato_soup_can_textured");
  SceneGenerationOptions generate;
  generate.config_path = options.out;
  generate.out_dir = dir / "data";
  generate.quiet = true;
  const auto summary = GenerateScenes(generate, nullptr);
  ASSERT_EQ(summary.arrangements.size(), 1u);
  const BopReader reader(dir / "data");
  const BopScene scene = reader.ReadScene("test", 0);
  EXPECT_EQ(scene.ImageIds().size(), config.camera.WorldFromCams().size());
  EXPECT_EQ(scene.gt.begin()->second.size(), 3u);
}

}  // namespace
}  // namespace posebench::pipelines
