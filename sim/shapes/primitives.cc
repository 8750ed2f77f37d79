#include "sim/shapes/primitives.h"

#include <cmath>
#include <numbers>
#include <unordered_map>

#include "core/error.h"

namespace posebench::sim {
namespace {

// Fills the single material and makes every triangle counter-clockwise seen from the side its
// vertex normals point to (so generators need not care about the order they emit).
void Finish(Mesh& mesh, const cv::Mat& texture_bgr) {
  POSEBENCH_CHECK(texture_bgr.empty() || texture_bgr.type() == CV_8UC3)
      << "textures are CV_8UC3 (BGR)";
  Material material;
  material.name = "procedural";
  material.base_color_bgr = texture_bgr;
  if (!texture_bgr.empty()) material.texture_source = "procedural";
  mesh.materials = {material};
  mesh.triangle_materials.assign(mesh.triangles.size(), 0);
  for (auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.positions_m[t[0]];
    const Eigen::Vector3f face = (mesh.positions_m[t[1]] - a).cross(mesh.positions_m[t[2]] - a);
    const Eigen::Vector3f normal = mesh.normals[t[0]] + mesh.normals[t[1]] + mesh.normals[t[2]];
    if (face.dot(normal) < 0) std::swap(t[1], t[2]);
  }
  mesh.format = "procedural";
  mesh.CheckConsistent();
}

}  // namespace

Mesh MakeQuadMesh(float width_m, float height_m, const cv::Mat& texture_bgr) {
  POSEBENCH_CHECK(width_m > 0 && height_m > 0);
  Mesh mesh;
  const float w = width_m / 2, h = height_m / 2;
  mesh.positions_m = {{-w, h, 0}, {w, h, 0}, {w, -h, 0}, {-w, -h, 0}};
  mesh.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  mesh.normals.assign(4, Eigen::Vector3f::UnitZ());
  mesh.triangles = {{0, 3, 2}, {0, 2, 1}};
  Finish(mesh, texture_bgr);
  return mesh;
}

Mesh MakeIcosphereMesh(float radius_m, int subdivisions, const cv::Mat& texture_bgr) {
  POSEBENCH_CHECK(radius_m > 0 && subdivisions >= 0 && subdivisions <= 8);
  const float g = (1.0f + std::sqrt(5.0f)) / 2;
  std::vector<Eigen::Vector3f> unit = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                                       {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                                       {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  for (auto& p : unit) p.normalize();
  std::vector<std::array<std::uint32_t, 3>> faces = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int level = 0; level < subdivisions; ++level) {
    std::unordered_map<std::uint64_t, std::uint32_t> midpoints;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const std::uint64_t key = (std::uint64_t{std::min(a, b)} << 32) | std::max(a, b);
      auto [it, inserted] = midpoints.try_emplace(key, static_cast<std::uint32_t>(unit.size()));
      if (inserted) unit.push_back((unit[a] + unit[b]).normalized());
      return it->second;
    };
    std::vector<std::array<std::uint32_t, 3>> finer;
    finer.reserve(faces.size() * 4);
    for (const auto& f : faces) {
      const std::uint32_t ab = midpoint(f[0], f[1]), bc = midpoint(f[1], f[2]),
                          ca = midpoint(f[2], f[0]);
      finer.push_back({f[0], ab, ca});
      finer.push_back({f[1], bc, ab});
      finer.push_back({f[2], ca, bc});
      finer.push_back({ab, bc, ca});
    }
    faces = std::move(finer);
  }
  Mesh mesh;
  mesh.normals = unit;
  mesh.positions_m.reserve(unit.size());
  mesh.uvs.reserve(unit.size());
  for (const auto& n : unit) {
    mesh.positions_m.push_back(n * radius_m);
    const float u = 0.5f + std::atan2(n.y(), n.x()) / (2 * std::numbers::pi_v<float>);
    const float v = std::acos(std::clamp(n.z(), -1.0f, 1.0f)) / std::numbers::pi_v<float>;
    mesh.uvs.emplace_back(u, v);
  }
  mesh.triangles = std::move(faces);
  Finish(mesh, texture_bgr);
  return mesh;
}

Mesh MakeTorusMesh(float major_radius_m, float minor_radius_m, int major_segments,
                   int minor_segments, const cv::Mat& texture_bgr) {
  POSEBENCH_CHECK(major_radius_m > minor_radius_m && minor_radius_m > 0);
  POSEBENCH_CHECK(major_segments >= 3 && minor_segments >= 3);
  Mesh mesh;
  const float two_pi = 2 * std::numbers::pi_v<float>;
  // One more vertex row and column than segments, so the UVs can reach 1 at the seams.
  for (int i = 0; i <= major_segments; ++i) {
    const float phi = two_pi * i / major_segments;
    for (int j = 0; j <= minor_segments; ++j) {
      const float theta = two_pi * j / minor_segments;
      const Eigen::Vector3f n(std::cos(theta) * std::cos(phi), std::cos(theta) * std::sin(phi),
                              std::sin(theta));
      const Eigen::Vector3f center(major_radius_m * std::cos(phi), major_radius_m * std::sin(phi),
                                   0);
      mesh.positions_m.push_back(center + minor_radius_m * n);
      mesh.normals.push_back(n);
      mesh.uvs.emplace_back(float(i) / major_segments, float(j) / minor_segments);
    }
  }
  const auto index = [&](int i, int j) {
    return static_cast<std::uint32_t>(i * (minor_segments + 1) + j);
  };
  for (int i = 0; i < major_segments; ++i)
    for (int j = 0; j < minor_segments; ++j) {
      mesh.triangles.push_back({index(i, j), index(i + 1, j), index(i + 1, j + 1)});
      mesh.triangles.push_back({index(i, j), index(i + 1, j + 1), index(i, j + 1)});
    }
  Finish(mesh, texture_bgr);
  return mesh;
}

Mesh MakeBoxMesh(const Eigen::Vector3f& size_m, int cells_per_edge, const cv::Mat& texture_bgr) {
  POSEBENCH_CHECK((size_m.array() > 0).all() && cells_per_edge >= 1);
  Mesh mesh;
  const Eigen::Vector3f half = size_m / 2;
  for (int axis = 0; axis < 3; ++axis)
    for (int sign : {-1, 1}) {
      Eigen::Vector3f normal = Eigen::Vector3f::Zero();
      normal[axis] = static_cast<float>(sign);
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const auto first = static_cast<std::uint32_t>(mesh.positions_m.size());
      const int n = cells_per_edge;
      for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
          Eigen::Vector3f p;
          p[axis] = sign * half[axis];
          p[a] = (2.0f * i / n - 1) * half[a];
          p[b] = (2.0f * j / n - 1) * half[b];
          mesh.positions_m.push_back(p);
          mesh.normals.push_back(normal);
          mesh.uvs.emplace_back(float(i) / n, float(j) / n);
        }
      const auto index = [&](int i, int j) { return first + std::uint32_t(i * (n + 1) + j); };
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          mesh.triangles.push_back({index(i, j), index(i + 1, j), index(i + 1, j + 1)});
          mesh.triangles.push_back({index(i, j), index(i + 1, j + 1), index(i, j + 1)});
        }
    }
  Finish(mesh, texture_bgr);
  return mesh;
}

}  // namespace posebench::sim
