#include "core/texture.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace posebench {

cv::Vec3f BaseColorBgr(const Mesh& mesh, std::size_t triangle, float w, float u, float v) {
  const auto& corner = mesh.triangles[triangle];
  const std::size_t material_index =
      triangle < mesh.triangle_materials.size() ? mesh.triangle_materials[triangle] : 0;
  const Material& material = mesh.materials[std::min(material_index, mesh.materials.size() - 1)];
  const Eigen::Vector4f& f = material.base_color_factor;
  cv::Vec3f base(f.z(), f.y(), f.x());
  if (!material.base_color_bgr.empty() && !mesh.uvs.empty()) {
    const Eigen::Vector2f uv =
        w * mesh.uvs[corner[0]] + u * mesh.uvs[corner[1]] + v * mesh.uvs[corner[2]];
    base = base.mul(SampleBilinearRepeat(material.base_color_bgr, uv.x(), uv.y()));
  } else if (!mesh.vertex_colors.empty()) {
    const Eigen::Vector3f rgb = w * mesh.vertex_colors[corner[0]] +
                                u * mesh.vertex_colors[corner[1]] +
                                v * mesh.vertex_colors[corner[2]];
    base = base.mul(cv::Vec3f(rgb.z(), rgb.y(), rgb.x()));
  }
  return base;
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
  const std::size_t material_index =
      triangle < mesh.triangle_materials.size() ? mesh.triangle_materials[triangle] : 0;
  const Material& material = mesh.materials[std::min(material_index, mesh.materials.size() - 1)];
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
  const Mesh& mesh = *mesh_;
  const std::optional<double> density = Log2TexelsPerMeter(mesh, triangle);
  if (!density || !(footprint_m > 0)) return BaseColorBgr(mesh, triangle, w, u, v);
  const std::size_t material_index =
      triangle < mesh.triangle_materials.size() ? mesh.triangle_materials[triangle] : 0;
  const std::size_t m = std::min(material_index, mesh.materials.size() - 1);
  const Eigen::Vector4f& f = mesh.materials[m].base_color_factor;
  const auto& corner = mesh.triangles[triangle];
  const Eigen::Vector2f uv =
      w * mesh.uvs[corner[0]] + u * mesh.uvs[corner[1]] + v * mesh.uvs[corner[2]];
  return cv::Vec3f(f.z(), f.y(), f.x())
      .mul(SampleTrilinearRepeat(mips_[m], uv.x(), uv.y(),
                                 static_cast<float>(*density + std::log2(footprint_m))));
}

}  // namespace posebench
