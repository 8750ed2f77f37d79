#include "core/io/glb_writer.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>

#include "core/error.h"
#include "core/io/mesh_io.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

std::uint32_t ReadU32(const std::string& bytes, size_t offset) {
  std::uint32_t value = 0;
  for (int i = 3; i >= 0; --i)
    value = (value << 8) | static_cast<unsigned char>(bytes.at(offset + i));
  return value;
}

// A textured quad (material 0) and an untextured triangle (material 1), with texels that differ
// everywhere so that a flipped or shifted texture is caught.
Mesh MakeTestMesh() {
  Mesh mesh;
  mesh.positions_m = {{0, 0, 0},    {0.1f, 0, 0},     {0.1f, 0.2f, 0}, {0, 0.2f, 0},
                      {0, 0, 0.3f}, {0.05f, 0, 0.3f}, {0, 0.05f, 0.3f}};
  mesh.normals.assign(mesh.positions_m.size(), Eigen::Vector3f::UnitZ());
  mesh.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.25f, 0.5f}, {0.5f, 0.5f}, {0.25f, 0.75f}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}};
  mesh.triangle_materials = {0, 0, 1};
  Material textured;
  textured.name = "label";
  textured.base_color_bgr = cv::Mat(24, 40, CV_8UC3);
  for (int r = 0; r < 24; ++r)
    for (int c = 0; c < 40; ++c)
      textured.base_color_bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(c * 6, r * 10, (r * 40 + c) % 256);
  Material plain;
  plain.name = "plain";
  plain.base_color_factor = Eigen::Vector4f(0.5f, 0.25f, 1.0f, 1.0f);
  mesh.materials = {textured, plain};
  return mesh;
}

TEST(GlbWriterTest, HeaderAndChunksFollowTheSpec) {
  testing::TempDir dir;
  const Mesh mesh = MakeTestMesh();
  SaveGlb(mesh, dir / "quad.glb");
  const std::string bytes = testing::ReadFile(dir / "quad.glb");
  ASSERT_GE(bytes.size(), 28u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  EXPECT_EQ(ReadU32(bytes, 4), 2u);
  EXPECT_EQ(ReadU32(bytes, 8), bytes.size());
  const std::uint32_t json_length = ReadU32(bytes, 12);
  EXPECT_EQ(json_length % 4, 0u);
  EXPECT_EQ(bytes.substr(16, 4), "JSON");
  const size_t bin_header = 20 + json_length;
  ASSERT_LE(bin_header + 8, bytes.size());
  const std::uint32_t bin_length = ReadU32(bytes, bin_header);
  EXPECT_EQ(bin_length % 4, 0u);
  EXPECT_EQ(bytes.substr(bin_header + 4, 4), std::string("BIN\0", 4));
  EXPECT_EQ(bin_header + 8 + bin_length, bytes.size());

  const auto gltf = nlohmann::json::parse(bytes.substr(20, json_length));
  EXPECT_EQ(gltf["asset"]["version"], "2.0");
  EXPECT_EQ(gltf["buffers"][0]["byteLength"], bin_length);
  ASSERT_EQ(gltf["meshes"].size(), 1u);
  const auto& primitives = gltf["meshes"][0]["primitives"];
  ASSERT_EQ(primitives.size(), 2u);  // one per material
  for (const auto& view : gltf["bufferViews"]) {
    EXPECT_EQ(view["byteOffset"].get<size_t>() % 4, 0u);
    EXPECT_LE(view["byteOffset"].get<size_t>() + view["byteLength"].get<size_t>(), bin_length);
  }
  // POSITION carries min/max (required by the spec), here of the quad's four vertices.
  const auto& position = gltf["accessors"][primitives[0]["attributes"]["POSITION"].get<int>()];
  EXPECT_EQ(position["count"], 4);
  EXPECT_FLOAT_EQ(position["min"][0].get<float>(), 0.0f);
  EXPECT_FLOAT_EQ(position["max"][0].get<float>(), 0.1f);
  EXPECT_FLOAT_EQ(position["max"][1].get<float>(), 0.2f);
  const auto& indices = gltf["accessors"][primitives[1]["indices"].get<int>()];
  EXPECT_EQ(indices["componentType"], 5125);  // uint32
  EXPECT_EQ(indices["count"], 3);
  // The texture is an embedded PNG; the untextured material keeps its factor only.
  ASSERT_EQ(gltf["images"].size(), 1u);
  EXPECT_EQ(gltf["images"][0]["mimeType"], "image/png");
  const auto& image_view = gltf["bufferViews"][gltf["images"][0]["bufferView"].get<int>()];
  const size_t png_offset = bin_header + 8 + image_view["byteOffset"].get<size_t>();
  EXPECT_EQ(bytes.substr(png_offset + 1, 3), "PNG");
  EXPECT_TRUE(gltf["materials"][0]["pbrMetallicRoughness"].contains("baseColorTexture"));
  EXPECT_FALSE(gltf["materials"][1]["pbrMetallicRoughness"].contains("baseColorTexture"));
  EXPECT_FLOAT_EQ(gltf["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"][1].get<float>(),
                  0.25f);
  // No temporary file is left beside the output.
  size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path()))
    ++files;
  EXPECT_EQ(files, 1u);
}

TEST(GlbWriterTest, TwoWritesAreByteIdentical) {
  testing::TempDir a, b;
  const Mesh mesh = MakeTestMesh();
  SaveGlb(mesh, a / "m.glb");
  SaveGlb(mesh, b / "m.glb");
  const std::string first = testing::ReadFile(a / "m.glb");
  EXPECT_FALSE(first.empty());
  EXPECT_EQ(first, testing::ReadFile(b / "m.glb"));
}

TEST(GlbWriterTest, RoundTripsThroughLoadMesh) {
  testing::TempDir dir;
  const Mesh mesh = MakeTestMesh();
  SaveGlb(mesh, dir / "m.glb");
  const Mesh loaded = LoadMesh(dir / "m.glb");
  EXPECT_EQ(loaded.format, "GLB");
  ASSERT_EQ(loaded.positions_m.size(), mesh.positions_m.size());
  ASSERT_EQ(loaded.uvs.size(), mesh.uvs.size());
  for (size_t i = 0; i < mesh.positions_m.size(); ++i) {
    EXPECT_EQ(loaded.positions_m[i], mesh.positions_m[i]) << i;
    EXPECT_EQ(loaded.normals[i], mesh.normals[i]) << i;
    EXPECT_EQ(loaded.uvs[i], mesh.uvs[i]) << i;
  }
  EXPECT_EQ(loaded.triangles, mesh.triangles);
  EXPECT_EQ(loaded.triangle_materials, mesh.triangle_materials);
  ASSERT_EQ(loaded.materials.size(), 2u);
  EXPECT_EQ(loaded.materials[0].name, "label");
  ASSERT_EQ(loaded.materials[0].base_color_bgr.type(), CV_8UC3);
  ASSERT_EQ(loaded.materials[0].base_color_bgr.size(), mesh.materials[0].base_color_bgr.size());
  EXPECT_EQ(
      cv::norm(loaded.materials[0].base_color_bgr, mesh.materials[0].base_color_bgr, cv::NORM_INF),
      0.0);
  EXPECT_TRUE(loaded.materials[1].base_color_bgr.empty());
  EXPECT_EQ(loaded.materials[1].base_color_factor, mesh.materials[1].base_color_factor);
}

TEST(GlbWriterTest, UnwritablePathThrowsInputErrorNamingIt) {
  testing::TempDir dir;
  // The folder would be a regular file.
  testing::WriteFile(dir / "file", "x");
  try {
    SaveGlb(MakeTestMesh(), dir / "file" / "m.glb");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind((dir / "file").string() + ": ", 0), 0u) << e.what();
  }
  EXPECT_EQ(testing::ReadFile(dir / "file"), "x");
}

TEST(GlbWriterTest, EmptyOrInconsistentMeshIsACheckError) {
  testing::TempDir dir;
  Mesh mesh = MakeTestMesh();
  mesh.triangles.clear();
  mesh.triangle_materials.clear();
  EXPECT_THROW(SaveGlb(mesh, dir / "m.glb"), CheckError);
  mesh = MakeTestMesh();
  mesh.triangles[0][1] = 99;
  EXPECT_THROW(SaveGlb(mesh, dir / "m.glb"), CheckError);
  EXPECT_FALSE(std::filesystem::exists(dir / "m.glb"));
}

}  // namespace
}  // namespace posebench
