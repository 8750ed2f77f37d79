#include "sim/shapes/support.h"

#include <cstdint>

#include "sim/shapes/option_checks.h"
#include "sim/shapes/textures.h"

namespace posebench::sim {
namespace {

using internal::CheckPositive;
using internal::ThrowField;

constexpr double kTableThicknessM = 0.04;

}  // namespace

void Support::Check() const {
  if (!(table_size_m.x() > 0) || !(table_size_m.y() > 0))
    ThrowField("table_size_m", "must be positive");
  if (kind != Kind::kTable) {
    if (!(bin_inner_size_m.minCoeff() > 0)) ThrowField("bin_inner_size_m", "must be positive");
    CheckPositive("wall_thickness_m", wall_thickness_m);
  }
}

double SupportSurfaceHeightM(const Support& support) {
  return support.kind == Support::Kind::kTable ? 0.0 : support.world_from_bin.translation().z();
}

std::vector<SupportBox> SupportBoxes(const Support& support) {
  std::vector<SupportBox> boxes;
  if (support.kind != Support::Kind::kBin) {
    boxes.push_back(
        {Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -kTableThicknessM / 2)),
         Eigen::Vector3d(support.table_size_m.x() / 2, support.table_size_m.y() / 2,
                         kTableThicknessM / 2)});
  }
  if (support.kind != Support::Kind::kTable) {
    const double x = support.bin_inner_size_m.x(), y = support.bin_inner_size_m.y();
    const double h = support.bin_inner_size_m.z(), t = support.wall_thickness_m;
    const auto add = [&](const Eigen::Vector3d& center_in_bin, const Eigen::Vector3d& half) {
      boxes.push_back(
          {support.world_from_bin * Pose(Eigen::Quaterniond::Identity(), center_in_bin), half});
    };
    add(Eigen::Vector3d(0, 0, -t / 2), Eigen::Vector3d(x / 2 + t, y / 2 + t, t / 2));  // floor
    for (const double s : {-1.0, 1.0}) {
      add(Eigen::Vector3d(s * (x / 2 + t / 2), 0, h / 2), Eigen::Vector3d(t / 2, y / 2 + t, h / 2));
      add(Eigen::Vector3d(0, s * (y / 2 + t / 2), h / 2), Eigen::Vector3d(x / 2, t / 2, h / 2));
    }
  }
  return boxes;
}

Mesh MakeSupportMesh(const Support& support, int texture_size_px, double uv_period_m) {
  support.Check();
  if (texture_size_px < 8 || texture_size_px > 8192)
    ThrowField("texture_size_px", "must be in 8..8192");
  CheckPositive("uv_period_m", uv_period_m);
  Mesh mesh;
  mesh.format = "procedural";
  Material material;
  material.name = "support_wood";
  material.base_color_bgr = MakeWoodTexture(texture_size_px);
  material.texture_source = "embedded";
  mesh.materials.push_back(material);
  for (const SupportBox& box : SupportBoxes(support)) {
    const Eigen::Matrix3d r = box.world_from_box.RotationMatrix();
    for (int axis = 0; axis < 3; ++axis) {
      for (const double s : {-1.0, 1.0}) {
        // Face with outward normal s * e_axis; (u, v) axes chosen so that u x v = normal.
        const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
        const std::uint32_t base = static_cast<std::uint32_t>(mesh.positions_m.size());
        const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
        for (const auto& corner : corners) {
          Eigen::Vector3d p_in_box = Eigen::Vector3d::Zero();
          p_in_box[axis] = s * box.half_extents_m[axis];
          p_in_box[ua] = corner[0] * box.half_extents_m[ua];
          p_in_box[va] = corner[1] * box.half_extents_m[va];
          const Eigen::Vector3d p = box.world_from_box * p_in_box;
          Eigen::Vector3d n_in_box = Eigen::Vector3d::Zero();
          n_in_box[axis] = s;
          mesh.positions_m.push_back(p.cast<float>());
          mesh.normals.push_back((r * n_in_box).cast<float>());
          // Texture in meters over the face, so wood scale is the same on every box.
          mesh.uvs.emplace_back(static_cast<float>(p_in_box[ua] / uv_period_m),
                                static_cast<float>(p_in_box[va] / uv_period_m));
        }
        if (s > 0) {
          mesh.triangles.push_back({base, base + 1, base + 2});
          mesh.triangles.push_back({base, base + 2, base + 3});
        } else {
          mesh.triangles.push_back({base, base + 2, base + 1});
          mesh.triangles.push_back({base, base + 3, base + 2});
        }
        mesh.triangle_materials.insert(mesh.triangle_materials.end(), 2, 0);
      }
    }
  }
  mesh.CheckConsistent();
  return mesh;
}

}  // namespace posebench::sim
