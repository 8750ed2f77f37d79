#include "core/texture.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace posebench {

namespace {

// The material of a triangle (the last one for an index beyond the list, the first without
// triangle materials).
std::size_t MaterialIndexOf(const Mesh& mesh, std::size_t triangle) {
  const std::size_t index =
      triangle < mesh.triangle_materials.size() ? mesh.triangle_materials[triangle] : 0;
  return std::min(index, mesh.materials.size() - 1);
}

// The material's factor times its texture as `sample(material index, u, v)` looks it up, or
// times the vertex colors.
template <typename Sample>
cv::Vec3f BaseColorWith(const Mesh& mesh, std::size_t triangle, float w, float u, float v,
                        const Sample& sample) {
  const auto& corner = mesh.triangles[triangle];
  const std::size_t m = MaterialIndexOf(mesh, triangle);
  const Material& material = mesh.materials[m];
  const Eigen::Vector4f& f = material.base_color_factor;
  cv::Vec3f base(f.z(), f.y(), f.x());
  if (!material.base_color_bgr.empty() && !mesh.uvs.empty()) {
    const Eigen::Vector2f uv =
        w * mesh.uvs[corner[0]] + u * mesh.uvs[corner[1]] + v * mesh.uvs[corner[2]];
    base = base.mul(sample(m, uv.x(), uv.y()));
  } else if (!mesh.vertex_colors.empty()) {
    const Eigen::Vector3f rgb = w * mesh.vertex_colors[corner[0]] +
                                u * mesh.vertex_colors[corner[1]] +
                                v * mesh.vertex_colors[corner[2]];
    base = base.mul(cv::Vec3f(rgb.z(), rgb.y(), rgb.x()));
  }
  return base;
}

}  // namespace

cv::Vec3f BaseColorBgr(const Mesh& mesh, std::size_t triangle, float w, float u, float v) {
  return BaseColorWith(mesh, triangle, w, u, v, [&](std::size_t m, float tex_u, float tex_v) {
    return SampleBilinearRepeat(mesh.materials[m].base_color_bgr, tex_u, tex_v);
  });
}

std::vector<cv::Mat> MipChain(const cv::Mat& texture_bgr) {
  std::vector<cv::Mat> levels{texture_bgr};
  while (levels.back().cols > 1 || levels.back().rows > 1) {
    const cv::Mat& last = levels.back();
    cv::Mat next;
    cv::resize(last, next,
               cv::Size(std::max(1, (last.cols + 1) / 2), std::max(1, (last.rows + 1) / 2)), 0, 0,
               cv::INTER_AREA);
    levels.push_back(next);
  }
  return levels;
}

std::optional<double> Log2TexelsPerMeter(const Mesh& mesh, std::size_t triangle) {
  if (mesh.uvs.empty() || triangle >= mesh.triangles.size()) return std::nullopt;
  const Material& material = mesh.materials[MaterialIndexOf(mesh, triangle)];
  if (material.base_color_bgr.empty()) return std::nullopt;
  const auto& c = mesh.triangles[triangle];
  const Eigen::Vector3d p0 = mesh.positions_m[c[0]].cast<double>();
  const double area_m2 = 0.5 * (mesh.positions_m[c[1]].cast<double>() - p0)
                                   .cross(mesh.positions_m[c[2]].cast<double>() - p0)
                                   .norm();
  const Eigen::Vector2d e1 = (mesh.uvs[c[1]] - mesh.uvs[c[0]]).cast<double>(),
                        e2 = (mesh.uvs[c[2]] - mesh.uvs[c[0]]).cast<double>();
  const double texel_area = 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x()) *
                            material.base_color_bgr.cols * material.base_color_bgr.rows;
  if (!(area_m2 > 0) || !(texel_area > 0) || !std::isfinite(texel_area / area_m2))
    return std::nullopt;
  return 0.5 * std::log2(texel_area / area_m2);
}

BaseColorSampler::BaseColorSampler(const Mesh& mesh) : mesh_(&mesh) {
  for (const Material& material : mesh.materials)
    mips_.push_back(material.base_color_bgr.empty() || mesh.uvs.empty()
                        ? std::vector<cv::Mat>()
                        : MipChain(material.base_color_bgr));
}

cv::Vec3f BaseColorSampler::At(std::size_t triangle, float w, float u, float v,
                               double footprint_m) const {
  const std::optional<double> density = Log2TexelsPerMeter(*mesh_, triangle);
  if (!density || !(footprint_m > 0)) return BaseColorBgr(*mesh_, triangle, w, u, v);
  const float level = static_cast<float>(*density + std::log2(footprint_m));
  return BaseColorWith(*mesh_, triangle, w, u, v, [&](std::size_t m, float tex_u, float tex_v) {
    return SampleTrilinearRepeat(mips_[m], tex_u, tex_v, level);
  });
}

}  // namespace posebench
