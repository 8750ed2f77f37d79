#include "core/io/ply.h"

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/io/mesh_io.h"
#include "tests/support/test_data.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

namespace fs = std::filesystem;
using testing::MakeTexturedBox;
using testing::MaxAbsDifference;
using testing::RandomImage;

// Writes mesh as dir/{stem}.ply, and dir/{stem}.png when textured, as the BOP writer writes a
// model: in mm about its bounding-box center. Returns the PLY's path.
fs::path WriteModelPly(const fs::path& dir, const std::string& stem, const Mesh& mesh) {
  const Eigen::AlignedBox3f box = mesh.BoundingBox();
  const Eigen::Vector3d center_m = (box.min().cast<double>() + box.max().cast<double>()) / 2.0;
  const BopPlyModel model = BuildBopPlyModel(mesh, center_m);
  std::string texture_file;
  if (!model.texture_bgr.empty()) {
    texture_file = stem + ".png";
    std::vector<uchar> png;
    cv::imencode(".png", model.texture_bgr, png);
    testing::WriteFile(dir / texture_file, std::string(png.begin(), png.end()));
  }
  testing::WriteFile(dir / (stem + ".ply"), EncodePly(model, texture_file));
  return dir / (stem + ".ply");
}

// ---------------------------------------------------------------------------------------------
// The model PLY written and read back (BopWriter::WriteModel and BopReader::ReadModel use the
// same steps; their tests are in core/bop/bop_dataset_test.cc).

TEST(PlyTest, AssimpReadsTheWrittenModelAsOurReaderDoes) {
  testing::TempDir dir;
  auto rng = testing::TestRng(12);
  const Mesh box = MakeTexturedBox({0.01f, 0.02f, 0.0f}, {0.05f, 0.08f, 0.03f},
                                   RandomImage(rng, 8, 16, CV_8UC3));
  const fs::path path = WriteModelPly(dir.path() / "models", "obj_000001", box);
  MeshLoadOptions millimeters;
  millimeters.scale = 0.001;
  const Mesh assimp = LoadMesh(path, millimeters);
  const Mesh ours = ReadBopPly(path);
  ASSERT_EQ(assimp.positions_m.size(), ours.positions_m.size());
  ASSERT_EQ(assimp.triangles.size(), ours.triangles.size());
  ASSERT_TRUE(assimp.IsTextured());
  EXPECT_EQ(fs::path(assimp.materials.at(0).texture_source).filename(), "obj_000001.png");
  for (size_t i = 0; i < ours.positions_m.size(); ++i) {
    EXPECT_LT((assimp.positions_m[i] - ours.positions_m[i]).norm(), 1e-7);
    EXPECT_LT((assimp.uvs[i] - ours.uvs[i]).norm(), 1e-6);
  }
}

TEST(PlyTest, SeveralMaterialsShareOneAtlasTexture) {
  testing::TempDir dir;
  auto rng = testing::TestRng(6);
  const cv::Mat texture = RandomImage(rng, 8, 16, CV_8UC3);
  Mesh mesh = MakeTexturedBox({0, 0, 0}, {0.1f, 0.1f, 0.1f}, texture);
  // Faces 0-1 (triangles 0-3) untextured red; the others tile the texture twice along u.
  Material red;
  red.base_color_factor = Eigen::Vector4f(1, 0, 0, 1);
  mesh.materials.push_back(red);
  for (int t = 0; t < 4; ++t) mesh.triangle_materials[t] = 1;
  for (size_t v = 8; v < mesh.uvs.size(); ++v) mesh.uvs[v].x() *= 2;
  const Mesh read = ReadBopPly(WriteModelPly(dir.path() / "models", "obj_000003", mesh));
  const cv::Mat& atlas = read.materials[0].base_color_bgr;
  // The texture tiled twice, above a 4-pixel patch of red.
  ASSERT_EQ(atlas.cols, 32);
  ASSERT_EQ(atlas.rows, 12);
  EXPECT_EQ(MaxAbsDifference(atlas(cv::Rect(0, 0, 16, 8)), texture), 0.0);
  EXPECT_EQ(MaxAbsDifference(atlas(cv::Rect(16, 0, 16, 8)), texture), 0.0);
  auto sample = [&](const Eigen::Vector2f& uv) {
    return atlas.at<cv::Vec3b>(std::min(int(uv.y() * atlas.rows), atlas.rows - 1),
                               std::min(int(uv.x() * atlas.cols), atlas.cols - 1));
  };
  for (size_t v = 0; v < 8; ++v) EXPECT_EQ(sample(read.uvs[v]), cv::Vec3b(0, 0, 255)) << v;
  // Textured vertices map into the tiled band: u halves (two tiles), v scales to its 8 rows.
  for (size_t v = 8; v < mesh.uvs.size(); ++v) {
    EXPECT_NEAR(read.uvs[v].x(), mesh.uvs[v].x() / 2, 1e-6) << v;
    EXPECT_NEAR(read.uvs[v].y() * atlas.rows, mesh.uvs[v].y() * texture.rows, 1e-4) << v;
  }
}

}  // namespace
}  // namespace posebench
