#include "sim/shapes/procedural_objects.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <tuple>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench::sim {
namespace {

constexpr int kSetSize = 10;
constexpr int kSmallTexturePx = 128;  // geometry tests do not need the full texture

// Radial distance from the body axis, which lies at x = bbox.min.x + radius (the handle of a mug
// is on +X, so the body alone reaches the -X side of the box).
double RadialDistance(const Eigen::Vector3f& p, double axis_x) {
  return std::hypot(p.x() - axis_x, static_cast<double>(p.y()));
}

TEST(ProceduralObjectsTest, TenObjectsCoverEveryKindAndAreDistinct) {
  std::set<ObjectKind> kinds;
  std::set<std::string> names, variants;
  std::set<std::uint64_t> seeds;
  for (int i = 0; i < kSetSize; ++i) {
    const ObjectSpec spec = MakeObjectSpec(0, i);
    kinds.insert(spec.kind);
    names.insert(spec.name);
    variants.insert(spec.variant);
    seeds.insert(spec.seed);
    EXPECT_EQ(spec.name.rfind("obj_", 0), 0u);
    EXPECT_NE(spec.name.find(ObjectKindName(spec.kind)), std::string::npos);
  }
  EXPECT_EQ(kinds.size(), 5u);
  EXPECT_EQ(names.size(), 10u);
  EXPECT_EQ(variants.size(), 10u);
  EXPECT_EQ(seeds.size(), 10u);
  EXPECT_EQ(MakeObjectSpec(0, 0).kind, ObjectKind::kBox);
  EXPECT_EQ(MakeObjectSpec(0, 4).kind, ObjectKind::kMug);
  // The seed of an object comes from (set seed, index) only.
  EXPECT_EQ(MakeObjectSpec(7, 3).seed, MakeObjectSpec(7, 3).seed);
  EXPECT_NE(MakeObjectSpec(7, 3).seed, MakeObjectSpec(8, 3).seed);
}

class ObjectGeometryTest : public ::testing::TestWithParam<int> {};

TEST_P(ObjectGeometryTest, IsCenteredRealisticClosedAndOutwardWound) {
  const ObjectSpec spec = MakeObjectSpec(testing::TestSeed(), GetParam());
  SCOPED_TRACE(spec.name + " (" + spec.variant + ")");
  const Mesh mesh = MakeObjectMesh(spec, kSmallTexturePx);
  EXPECT_NO_THROW(mesh.CheckConsistent());
  ASSERT_TRUE(mesh.IsTextured());
  ASSERT_EQ(mesh.materials.size(), 1u);

  // Realistic size, centered, and the size the spec promises.
  const Eigen::AlignedBox3f box = mesh.BoundingBox();
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(box.sizes()[k], 0.04f) << "axis " << k;
    EXPECT_LE(box.sizes()[k], 0.30f) << "axis " << k;
    EXPECT_NEAR(box.center()[k], 0.0f, 1e-5f) << "axis " << k;
  }
  Eigen::Vector3d expected;
  switch (spec.kind) {
    case ObjectKind::kBox:
      expected = {spec.width_m, spec.depth_m, spec.height_m};
      break;
    case ObjectKind::kMug:
      expected = {2 * spec.radius_m + spec.handle_reach_m, 2 * spec.radius_m, spec.height_m};
      break;
    default:
      expected = {2 * spec.radius_m, 2 * spec.radius_m, spec.height_m};
  }
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(box.sizes()[k], expected[k], 1e-5) << "axis " << k;

  // Every triangle has area and faces the way its vertex normals do (outward), so the winding
  // is counter-clockwise seen from outside.
  double volume = 0;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d a = mesh.positions_m[tri[0]].cast<double>();
    const Eigen::Vector3d b = mesh.positions_m[tri[1]].cast<double>();
    const Eigen::Vector3d c = mesh.positions_m[tri[2]].cast<double>();
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    ASSERT_GT(0.5 * cross.norm(), 1e-10) << "triangle " << t;
    const Eigen::Vector3d n =
        (mesh.normals[tri[0]] + mesh.normals[tri[1]] + mesh.normals[tri[2]]).cast<double>();
    ASSERT_GT(cross.normalized().dot(n.normalized()), 0.3) << "triangle " << t;
    volume += a.dot(b.cross(c)) / 6;
  }
  EXPECT_GT(volume, 0.0);

  // Closed and consistently oriented: with coincident vertices (seams, creases) welded, every
  // directed edge has exactly one opposite edge.
  std::map<std::tuple<float, float, float>, std::uint32_t> weld;
  std::vector<std::uint32_t> id(mesh.positions_m.size());
  for (size_t i = 0; i < id.size(); ++i) {
    const auto& p = mesh.positions_m[i];
    id[i] = weld.emplace(std::make_tuple(p.x() + 0.0f, p.y() + 0.0f, p.z() + 0.0f),
                         static_cast<std::uint32_t>(weld.size()))
                .first->second;
  }
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& tri : mesh.triangles)
    for (int k = 0; k < 3; ++k) ++directed[{id[tri[k]], id[tri[(k + 1) % 3]]}];
  size_t open_edges = 0, doubled_edges = 0;
  for (const auto& [edge, count] : directed) {
    if (count > 1) ++doubled_edges;
    auto opposite = directed.find({edge.second, edge.first});
    if (opposite == directed.end() || opposite->second != count) ++open_edges;
  }
  EXPECT_EQ(open_edges, 0u);
  EXPECT_EQ(doubled_edges, 0u);

  // UVs inside the atlas, and texture area per surface area about the same on every triangle:
  // one scale for the whole atlas, no heavy stretching, and no triangle spanning the texture
  // across a cylinder's seam (which would be some 60 times the others).
  for (const auto& uv : mesh.uvs) {
    EXPECT_GE(uv.minCoeff(), 0.0f);
    EXPECT_LE(uv.maxCoeff(), 1.0f);
  }
  std::vector<double> texels_per_area;
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector2d du = (mesh.uvs[tri[1]] - mesh.uvs[tri[0]]).cast<double>();
    const Eigen::Vector2d dv = (mesh.uvs[tri[2]] - mesh.uvs[tri[0]]).cast<double>();
    const Eigen::Vector3d e1 = (mesh.positions_m[tri[1]] - mesh.positions_m[tri[0]]).cast<double>();
    const Eigen::Vector3d e2 = (mesh.positions_m[tri[2]] - mesh.positions_m[tri[0]]).cast<double>();
    texels_per_area.push_back(std::abs(du.x() * dv.y() - du.y() * dv.x()) / e1.cross(e2).norm());
  }
  std::vector<double> sorted = texels_per_area;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (size_t t = 0; t < texels_per_area.size(); ++t) {
    ASSERT_GT(texels_per_area[t], 0.1 * median) << "triangle " << t;
    ASSERT_LT(texels_per_area[t], 10 * median) << "triangle " << t;
  }
  // Unit normals.
  for (const auto& n : mesh.normals) ASSERT_NEAR(n.norm(), 1.0f, 1e-5f);
}

INSTANTIATE_TEST_SUITE_P(AllOfTheDefaultSet, ObjectGeometryTest, ::testing::Range(0, kSetSize));

TEST(ProceduralObjectsTest, MugIsOpenOnTopAndHasAHandle) {
  for (int index : {4, 9}) {
    const ObjectSpec spec = MakeObjectSpec(0, index);
    ASSERT_EQ(spec.kind, ObjectKind::kMug);
    const Mesh mesh = MakeObjectMesh(spec, kSmallTexturePx);
    const Eigen::AlignedBox3f box = mesh.BoundingBox();
    const double axis_x = box.min().x() + spec.radius_m;
    const double inner_radius = spec.radius_m - spec.wall_m;
    size_t handle_vertices = 0, inside_vertices = 0;
    double highest_inside_z = -1;
    for (const auto& p : mesh.positions_m) {
      const double r = RadialDistance(p, axis_x);
      if (r > spec.radius_m + 0.01) ++handle_vertices;
      // Well inside the inner wall there is only the inner bottom: nothing closes the top.
      if (r < inner_radius - 0.005) {
        ++inside_vertices;
        highest_inside_z = std::max(highest_inside_z, static_cast<double>(p.z()));
      }
    }
    EXPECT_GT(handle_vertices, 100u);
    EXPECT_GT(inside_vertices, 0u);
    EXPECT_LT(highest_inside_z, box.min().z() + 0.02);
    EXPECT_GT(highest_inside_z, box.min().z() + 0.003);  // a floor above the outer bottom
    // The rim is at the top: the highest vertices lie within the wall.
    for (const auto& p : mesh.positions_m)
      if (p.z() > box.max().z() - 1e-5f) {
        const double r = RadialDistance(p, axis_x);
        EXPECT_GE(r, inner_radius - 1e-4);
        EXPECT_LE(r, spec.radius_m + 1e-4);
      }
  }
}

TEST(ProceduralObjectsTest, MeshIsAPureFunctionOfTheSpec) {
  const ObjectSpec spec = MakeObjectSpec(5, 2);
  const Mesh a = MakeObjectMesh(spec, kSmallTexturePx);
  const Mesh b = MakeObjectMesh(spec, kSmallTexturePx);
  EXPECT_EQ(a.positions_m, b.positions_m);
  EXPECT_EQ(a.uvs, b.uvs);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(cv::norm(a.materials[0].base_color_bgr, b.materials[0].base_color_bgr, cv::NORM_INF),
            0);
  const Mesh other = MakeObjectMesh(MakeObjectSpec(6, 2), kSmallTexturePx);
  EXPECT_NE(a.positions_m, other.positions_m);
}

}  // namespace
}  // namespace posebench::sim
