#include "tests/support/test_data.h"

#include <cstdint>
#include <cstdlib>

namespace posebench::testing {

cv::Mat RandomImage(std::mt19937_64& rng, int rows, int cols, int type) {
  cv::Mat image(rows, cols, type);
  cv::RNG cv_rng(rng());
  cv_rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

double MaxAbsDifference(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

Mesh MakeTexturedBox(const Eigen::Vector3f& min_m, const Eigen::Vector3f& max_m,
                     const cv::Mat& texture_bgr) {
  Mesh mesh;
  const Eigen::Vector3f center = (min_m + max_m) / 2, half = (max_m - min_m) / 2;
  // (normal, u axis, v axis) with u x v = normal; axes 1, 2, 3 = x, y, z, negative = minus.
  const int faces[6][3] = {{1, 2, 3}, {-1, 3, 2}, {2, 3, 1}, {-2, 1, 3}, {3, 1, 2}, {-3, 2, 1}};
  auto axis = [](int signed_axis) {
    Eigen::Vector3f a = Eigen::Vector3f::Zero();
    a[std::abs(signed_axis) - 1] = signed_axis < 0 ? -1.0f : 1.0f;
    return a;
  };
  for (const auto& face : faces) {
    const Eigen::Vector3f n = axis(face[0]), u = axis(face[1]), v = axis(face[2]);
    const std::uint32_t base = static_cast<std::uint32_t>(mesh.positions_m.size());
    const float corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (const auto& corner : corners) {
      const Eigen::Vector3f offset = n + corner[0] * u + corner[1] * v;
      mesh.positions_m.push_back(center + offset.cwiseProduct(half));
      mesh.normals.push_back(n);
      mesh.uvs.emplace_back((corner[0] + 1) / 2, (1 - corner[1]) / 2);
    }
    mesh.triangles.push_back({base, base + 1, base + 2});
    mesh.triangles.push_back({base, base + 2, base + 3});
  }
  mesh.triangle_materials.assign(mesh.triangles.size(), 0);
  Material material;
  material.name = "box";
  material.base_color_bgr = texture_bgr;
  material.texture_source = "embedded";
  mesh.materials.push_back(material);
  mesh.source_path = "test/box.glb";
  mesh.format = "GLB";
  mesh.CheckConsistent();
  return mesh;
}

}  // namespace posebench::testing
