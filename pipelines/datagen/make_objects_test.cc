#include "pipelines/datagen/make_objects.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/mesh_io.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {

using sim::MakeObjectMesh;
using sim::MakeObjectSpec;
using sim::ObjectKindName;
using sim::ObjectSpec;
namespace {

constexpr int kSetSize = 10;

std::vector<std::string> ListDir(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(MakeObjectsTest, SameSeedWritesByteIdenticalFilesAndOtherSeedsDiffer) {
  testing::TempDir a, b, c, d;
  MakeObjectsOptions options;
  options.count = 5;
  options.texture_size_px = 256;
  options.out_dir = a.path();
  const std::vector<ObjectSpec> specs = MakeObjects(options);
  options.out_dir = b.path();
  MakeObjects(options);
  ASSERT_EQ(specs.size(), 5u);
  const std::vector<std::string> files = ListDir(a.path());
  ASSERT_EQ(files.size(), 6u);  // five objects and objects.json
  EXPECT_EQ(files, ListDir(b.path()));
  for (const std::string& name : files)
    EXPECT_EQ(testing::ReadFile(a / name), testing::ReadFile(b / name)) << name;

  options.seed = 1;
  options.out_dir = c.path();
  MakeObjects(options);
  for (const std::string& name : files)
    EXPECT_NE(testing::ReadFile(a / name), testing::ReadFile(c / name)) << name;

  // Object i does not depend on how many objects are made.
  options.seed = 0;
  options.count = 2;
  options.out_dir = d.path();
  MakeObjects(options);
  for (const std::string name : {"obj_01_box.glb", "obj_02_can.glb"})
    EXPECT_EQ(testing::ReadFile(a / name), testing::ReadFile(d / name)) << name;
}

TEST(MakeObjectsTest, ObjectsJsonDescribesTheFilesItLists) {
  testing::TempDir dir;
  MakeObjectsOptions options;
  options.count = 5;
  options.seed = 3;
  options.texture_size_px = 256;
  options.out_dir = dir.path();
  const std::vector<ObjectSpec> specs = MakeObjects(options);
  const auto json = nlohmann::json::parse(testing::ReadFile(dir / "objects.json"));
  EXPECT_EQ(json["seed"], 3);
  EXPECT_EQ(json["units"], "m");
  ASSERT_EQ(json["objects"].size(), 5u);
  for (size_t i = 0; i < specs.size(); ++i) {
    const auto& entry = json["objects"][i];
    EXPECT_EQ(entry["name"], specs[i].name);
    EXPECT_EQ(entry["kind"], ObjectKindName(specs[i].kind));
    EXPECT_EQ(entry["file"], specs[i].file);
    const Mesh mesh = LoadMesh(dir / specs[i].file);
    EXPECT_EQ(mesh.triangles.size(), entry["triangle_count"].get<size_t>());
    EXPECT_EQ(mesh.triangles.size(), specs[i].triangle_count);
    const Eigen::Vector3f size = mesh.BoundingBox().sizes();
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(size[k], entry["size_m"][k].get<double>(), 1e-6);
      EXPECT_NEAR(size[k], specs[i].size_m[k], 1e-6);
    }
    EXPECT_NEAR(mesh.DiameterM(), entry["diameter_m"].get<double>(), 1e-6);
    EXPECT_GT(specs[i].diameter_m, size.maxCoeff());
    EXPECT_TRUE(mesh.IsTextured());
    const cv::Mat& texture = mesh.materials[0].base_color_bgr;
    EXPECT_EQ(std::max(texture.cols, texture.rows), 256);
  }
}

// The message of an InputError, or "" when none was thrown.
template <typename F>
std::string InputErrorMessage(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MakeObjectsTest, BadInputThrowsInputErrorAndWritesNothing) {
  testing::TempDir dir;
  MakeObjectsOptions options;
  options.out_dir = dir / "out";
  options.count = 0;
  EXPECT_EQ(InputErrorMessage([&] { MakeObjects(options); }).rfind("--count: ", 0), 0u);
  options.count = -3;
  EXPECT_EQ(InputErrorMessage([&] { MakeObjects(options); }).rfind("--count: ", 0), 0u);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));

  // Not empty, without overwrite.
  options.count = 1;
  options.texture_size_px = 128;
  testing::WriteFile(dir / "out" / "notes.txt", "mine");
  EXPECT_EQ(
      InputErrorMessage([&] { MakeObjects(options); }).rfind((dir / "out").string() + ": ", 0), 0u);
  EXPECT_EQ(ListDir(dir / "out"), std::vector<std::string>{"notes.txt"});

  // A folder that cannot be created (its parent is a file), and a file in place of the folder.
  testing::WriteFile(dir / "file", "x");
  options.out_dir = dir / "file" / "sub";
  EXPECT_EQ(
      InputErrorMessage([&] { MakeObjects(options); }).rfind(options.out_dir.string() + ": ", 0),
      0u);
  options.out_dir = dir / "file";
  EXPECT_EQ(
      InputErrorMessage([&] { MakeObjects(options); }).rfind(options.out_dir.string() + ": ", 0),
      0u);
  EXPECT_EQ(testing::ReadFile(dir / "file"), "x");
  EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{"file", "out"}));

  options.out_dir = dir / "out2";
  options.texture_size_px = 10;
  EXPECT_EQ(InputErrorMessage([&] { MakeObjects(options); }).rfind("--texture-size: ", 0), 0u);
  options.texture_size_px = 128;
  options.out_dir.clear();
  EXPECT_EQ(InputErrorMessage([&] { MakeObjects(options); }).rfind("--out: ", 0), 0u);
  EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{"file", "out"}));
}

TEST(MakeObjectsTest, OverwriteReplacesOnlyTheObjectFiles) {
  testing::TempDir dir;
  testing::WriteFile(dir / "README.md", "# the set\n");
  testing::WriteFile(dir / "obj_07_jar.glb", "stale");
  testing::WriteFile(dir / "objects.json", "{}");
  testing::WriteFile(dir / ".obj_01_box.glb.999999999.0.posebench-tmp", "killed run");
  MakeObjectsOptions options;
  options.count = 2;
  options.texture_size_px = 128;
  options.out_dir = dir.path();
  options.overwrite = true;
  MakeObjects(options);
  EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{"README.md", "obj_01_box.glb",
                                                           "obj_02_can.glb", "objects.json"}));
  EXPECT_EQ(testing::ReadFile(dir / "README.md"), "# the set\n");
  EXPECT_EQ(nlohmann::json::parse(testing::ReadFile(dir / "objects.json"))["objects"].size(), 2u);
}

TEST(MakeObjectsTest, SiftFindsHundredsOfKeypointsOnEveryTexture) {
  const auto sift = cv::SIFT::create();
  int fewest = std::numeric_limits<int>::max();
  for (int i = 0; i < kSetSize; ++i) {
    const ObjectSpec spec = MakeObjectSpec(0, i);
    const Mesh mesh = MakeObjectMesh(spec, MakeObjectsOptions().texture_size_px);
    cv::Mat gray;
    cv::cvtColor(mesh.materials[0].base_color_bgr, gray, cv::COLOR_BGR2GRAY);
    std::vector<cv::KeyPoint> keypoints;
    sift->detect(gray, keypoints);
    EXPECT_GE(keypoints.size(), 200u) << spec.name;
    fewest = std::min(fewest, static_cast<int>(keypoints.size()));
  }
  std::printf("fewest SIFT keypoints on a texture of the default set: %d\n", fewest);
}

}  // namespace
}  // namespace posebench::pipelines
