#pragma once
// PLY meshes as BOP stores its models (models/obj_{obj_id:06d}.ply): the reader bop_toolkit's files
// need, and the writer's two steps (BuildBopPlyModel, EncodePly) that the BOP dataset writer
// (core/bop/) puts under its file names beside models_info.json.

#include <array>
#include <bit>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/mesh.h"

namespace posebench {

static_assert(std::endian::native == std::endian::little,
              "the binary PLY writer and reader assume a little-endian host");

// A model as the PLY writer emits it: binary little-endian with the properties and types
// bop_toolkit's load_ply reads (float x y z nx ny nz, uchar red green blue or float texture_u
// texture_v, "property list uchar int vertex_indices"; its binary reader knows only float,
// double, int and uchar).
struct BopPlyModel {
  std::vector<Eigen::Vector3f> positions_mm;
  std::vector<Eigen::Vector3f> normals;
  std::vector<Eigen::Vector2f> uvs;  // BOP's: v up, (0, 0) the bottom-left of the texture
  std::vector<std::array<std::uint8_t, 3>> colors_rgb;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  cv::Mat texture_bgr;
};

// The model of mesh (meters) in mm about center_m. A vertex shared by triangles of several
// materials is emitted once per material. Textured meshes: all textured materials (base color
// factor baked in, tiled where UVs leave [0, 1]) and a color patch for each untextured material
// are stacked into texture_bgr, BOP's one texture per model; untextured meshes get per-vertex
// colors (vertex colors times the material's base color factor).
BopPlyModel BuildBopPlyModel(const Mesh& mesh, const Eigen::Vector3d& center_m);

// The PLY file's bytes; texture_file (the texture image's name beside it, "" = none) goes in a
// "comment TextureFile" line.
std::string EncodePly(const BopPlyModel& model, const std::string& texture_file);

// Reads a PLY mesh (ascii or binary, the properties bop_toolkit's load_ply knows: x y z, nx ny
// nz, red green blue, texture_u texture_v, "comment TextureFile") into a Mesh with positions in
// meters (meters_per_unit = 0.001 for BOP's mm). v is flipped to the Mesh convention (top-left
// origin). Normals are computed when absent. Throws InputError naming the file.
// posebench::LoadMesh (assimp) reads the same files too.
Mesh ReadBopPly(const std::filesystem::path& path, double meters_per_unit = 0.001);

// Throws InputError naming the file when its header is not PLY or declares more items than the
// file's size can hold (a lying count would make a loader allocate or loop for ever). Reads the
// header only; any loader can be given the file afterwards.
void CheckPlyDeclaredSize(const std::filesystem::path& path);

}  // namespace posebench
