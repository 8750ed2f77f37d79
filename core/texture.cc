#include "core/texture.h"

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

}  // namespace posebench
