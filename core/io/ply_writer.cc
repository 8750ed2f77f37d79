#include "core/io/ply.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/util.h"

namespace posebench {
namespace {

// Largest side of one material's band in the texture atlas (keeps tiled textures bounded).
constexpr int kMaxTextureBandSidePx = 8192;
// Side of the solid patch that stands for an untextured material in the atlas.
constexpr int kColorPatchSidePx = 4;
// UVs within this of an integer are treated as on it when counting texture tiles.
constexpr double kUvTileEpsilon = 1e-4;

std::uint8_t ToByte(double value01) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(value01 * 255.0), 0L, 255L));
}

// One material's part of the texture atlas and how its UVs map into it.
struct AtlasBand {
  cv::Mat image;
  bool textured = false;
  double u0 = 0, v0 = 0;  // first tile (integer UVs)
  int tiles_u = 1, tiles_v = 1;
  int y_px = 0;  // top row in the atlas
};

template <typename T>
void AppendBinary(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

}  // namespace

BopPlyModel BuildBopPlyModel(const Mesh& mesh, const Eigen::Vector3d& center_m) {
  const size_t n = mesh.positions_m.size();
  const size_t n_materials = mesh.materials.size();
  // A vertex shared by triangles of several materials is emitted once per material, since a PLY
  // vertex has one UV (or color).
  std::vector<std::vector<std::uint32_t>> vertex_materials(n);
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    for (std::uint32_t v : mesh.triangles[t]) {
      auto& list = vertex_materials[v];
      if (std::find(list.begin(), list.end(), mesh.triangle_materials[t]) == list.end())
        list.push_back(mesh.triangle_materials[t]);
    }
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> emitted(n);  // material, out
  std::vector<std::uint32_t> out_source, out_material;
  for (size_t v = 0; v < n; ++v) {
    auto& list = vertex_materials[v];
    if (list.empty()) list.push_back(0);  // unreferenced: kept so the bounding box is the same
    std::sort(list.begin(), list.end());
    for (std::uint32_t m : list) {
      emitted[v].emplace_back(m, static_cast<std::uint32_t>(out_source.size()));
      out_source.push_back(static_cast<std::uint32_t>(v));
      out_material.push_back(m);
    }
  }
  auto output_index = [&](std::uint32_t v, std::uint32_t m) {
    for (const auto& [material, index] : emitted[v])
      if (material == m) return index;
    POSEBENCH_CHECK(false) << "vertex " << v << " not emitted for material " << m;
    return 0u;
  };

  BopPlyModel model;
  for (size_t i = 0; i < out_source.size(); ++i) {
    const Eigen::Vector3d p = (mesh.positions_m[out_source[i]].cast<double>() - center_m) * kMmPerM;
    model.positions_mm.push_back(p.cast<float>());
    model.normals.push_back(mesh.normals[out_source[i]]);
  }
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const std::uint32_t m = mesh.triangle_materials[t];
    model.triangles.push_back({output_index(mesh.triangles[t][0], m),
                               output_index(mesh.triangles[t][1], m),
                               output_index(mesh.triangles[t][2], m)});
  }

  if (!mesh.IsTextured()) {
    for (size_t i = 0; i < out_source.size(); ++i) {
      const Eigen::Vector4f& factor = mesh.materials[out_material[i]].base_color_factor;
      const Eigen::Vector3f color =
          mesh.vertex_colors.empty() ? Eigen::Vector3f::Ones() : mesh.vertex_colors[out_source[i]];
      model.colors_rgb.push_back({ToByte(color.x() * factor.x()), ToByte(color.y() * factor.y()),
                                  ToByte(color.z() * factor.z())});
    }
    return model;
  }

  // Textured: BOP has one texture per model, so every material gets a band of one atlas.
  std::vector<AtlasBand> bands(n_materials);
  std::vector<Eigen::Vector2d> uv_min(n_materials, Eigen::Vector2d::Constant(1e300));
  std::vector<Eigen::Vector2d> uv_max(n_materials, Eigen::Vector2d::Constant(-1e300));
  for (size_t i = 0; i < out_source.size(); ++i) {
    const Eigen::Vector2d uv = mesh.uvs[out_source[i]].cast<double>();
    uv_min[out_material[i]] = uv_min[out_material[i]].cwiseMin(uv);
    uv_max[out_material[i]] = uv_max[out_material[i]].cwiseMax(uv);
  }
  int atlas_width = 0, atlas_height = 0;
  for (size_t m = 0; m < n_materials; ++m) {
    const Material& material = mesh.materials[m];
    AtlasBand& band = bands[m];
    const cv::Scalar factor_bgr(material.base_color_factor.z(), material.base_color_factor.y(),
                                material.base_color_factor.x());
    if (!material.base_color_bgr.empty() && uv_min[m].x() <= uv_max[m].x()) {
      band.textured = true;
      // Textures repeat outside [0, 1]: the band holds as many tiles as the UVs span.
      band.u0 = std::floor(uv_min[m].x() + kUvTileEpsilon);
      band.v0 = std::floor(uv_min[m].y() + kUvTileEpsilon);
      band.tiles_u = std::max(1, int(std::ceil(uv_max[m].x() - kUvTileEpsilon) - band.u0));
      band.tiles_v = std::max(1, int(std::ceil(uv_max[m].y() - kUvTileEpsilon) - band.v0));
      cv::Mat tile;
      material.base_color_bgr.convertTo(tile, CV_8UC3);
      const double scale =
          std::min(1.0, double(kMaxTextureBandSidePx) /
                            std::max(tile.cols * band.tiles_u, tile.rows * band.tiles_v));
      if (scale < 1.0)
        cv::resize(
            tile, tile,
            cv::Size(std::max(1, int(tile.cols * scale)), std::max(1, int(tile.rows * scale))), 0,
            0, cv::INTER_AREA);
      if (factor_bgr != cv::Scalar(1, 1, 1)) cv::multiply(tile, factor_bgr, tile);
      band.image = cv::repeat(tile, band.tiles_v, band.tiles_u);
    } else {
      band.image = cv::Mat(kColorPatchSidePx, kColorPatchSidePx, CV_8UC3, factor_bgr * 255.0);
    }
    band.y_px = atlas_height;
    atlas_height += band.image.rows;
    atlas_width = std::max(atlas_width, band.image.cols);
  }
  model.texture_bgr = cv::Mat::zeros(atlas_height, atlas_width, CV_8UC3);
  for (const AtlasBand& band : bands)
    band.image.copyTo(model.texture_bgr(cv::Rect(0, band.y_px, band.image.cols, band.image.rows)));

  for (size_t i = 0; i < out_source.size(); ++i) {
    const AtlasBand& band = bands[out_material[i]];
    double u_px, v_px;  // atlas pixel coordinates, top-left origin (the Mesh convention)
    if (band.textured) {
      const Eigen::Vector2d uv = mesh.uvs[out_source[i]].cast<double>();
      u_px = (uv.x() - band.u0) / band.tiles_u * band.image.cols;
      v_px = band.y_px + (uv.y() - band.v0) / band.tiles_v * band.image.rows;
    } else {
      u_px = band.image.cols / 2.0;
      v_px = band.y_px + band.image.rows / 2.0;
    }
    // bop_toolkit's renderers flip the image before upload: texture_v runs bottom-up.
    model.uvs.emplace_back(float(u_px / atlas_width), float(1.0 - v_px / atlas_height));
  }
  return model;
}

std::string EncodePly(const BopPlyModel& model, const std::string& texture_file) {
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\n";
  if (!texture_file.empty()) header << "comment TextureFile " << texture_file << "\n";
  header << "comment posebench: units mm, origin at the bounding-box center\n";
  header << "element vertex " << model.positions_mm.size() << "\n"
         << "property float x\nproperty float y\nproperty float z\n"
         << "property float nx\nproperty float ny\nproperty float nz\n";
  if (!model.colors_rgb.empty())
    header << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!model.uvs.empty()) header << "property float texture_u\nproperty float texture_v\n";
  header << "element face " << model.triangles.size() << "\n"
         << "property list uchar int vertex_indices\nend_header\n";
  std::string out = header.str();
  out.reserve(out.size() + model.positions_mm.size() * 32 + model.triangles.size() * 13);
  for (size_t i = 0; i < model.positions_mm.size(); ++i) {
    for (int k = 0; k < 3; ++k) AppendBinary(out, model.positions_mm[i][k]);
    for (int k = 0; k < 3; ++k) AppendBinary(out, model.normals[i][k]);
    if (!model.colors_rgb.empty())
      for (int k = 0; k < 3; ++k) AppendBinary(out, model.colors_rgb[i][k]);
    if (!model.uvs.empty())
      for (int k = 0; k < 2; ++k) AppendBinary(out, model.uvs[i][k]);
  }
  for (const auto& triangle : model.triangles) {
    AppendBinary(out, std::uint8_t{3});
    for (std::uint32_t index : triangle) AppendBinary(out, static_cast<std::int32_t>(index));
  }
  return out;
}

}  // namespace posebench
