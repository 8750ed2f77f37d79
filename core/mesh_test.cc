#include "core/mesh.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

double BruteForceDiameter(const std::vector<Eigen::Vector3f>& points) {
  double best = 0;
  for (size_t i = 0; i < points.size(); ++i)
    for (size_t j = i + 1; j < points.size(); ++j)
      best = std::max(best, (points[i] - points[j]).cast<double>().squaredNorm());
  return std::sqrt(best);
}

TEST(MeshTest, DiameterEqualsBruteForceOnRandomShapes) {
  auto rng = testing::TestRng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<Eigen::Vector3f> points;
    const int n = 10 + trial * 97;
    const Eigen::Vector3f axes(u(rng) + 1.5f, 0.3f * (u(rng) + 1.5f), 0.1f * (u(rng) + 1.5f));
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3f p(u(rng), u(rng), u(rng));
      // Alternate point clouds in a box, on a sphere (the hard case: many near-ties) and
      // on an anisotropic ellipsoid.
      if (trial % 3 == 1) p.normalize();
      if (trial % 3 == 2) p = p.normalized().cwiseProduct(axes);
      points.push_back(p);
    }
    EXPECT_DOUBLE_EQ(PointSetDiameter(points), BruteForceDiameter(points)) << "trial " << trial;
  }
}

TEST(MeshTest, DiameterOfDegenerateSets) {
  EXPECT_EQ(PointSetDiameter({}), 0.0);
  EXPECT_EQ(PointSetDiameter({Eigen::Vector3f(1, 2, 3)}), 0.0);
  std::vector<Eigen::Vector3f> same(100, Eigen::Vector3f(1, 1, 1));
  EXPECT_EQ(PointSetDiameter(same), 0.0);
  EXPECT_NEAR(PointSetDiameter({Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(3, 4, 0)}), 5.0, 1e-12);
}

Mesh UnitCube() {
  Mesh mesh;
  for (int i = 0; i < 8; ++i)
    mesh.positions_m.emplace_back(i & 1 ? 0.5f : -0.5f, i & 2 ? 0.5f : -0.5f, i & 4 ? 0.5f : -0.5f);
  mesh.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                    {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  mesh.triangle_materials.assign(mesh.triangles.size(), 0);
  mesh.materials.push_back(Material{});
  mesh.ComputeVertexNormals();
  return mesh;
}

TEST(MeshTest, BoundingBoxDiameterAndNormalsOfACube) {
  const Mesh cube = UnitCube();
  const auto box = cube.BoundingBox();
  EXPECT_TRUE(box.min().isApprox(Eigen::Vector3f(-0.5f, -0.5f, -0.5f)));
  EXPECT_TRUE(box.max().isApprox(Eigen::Vector3f(0.5f, 0.5f, 0.5f)));
  EXPECT_NEAR(cube.DiameterM(), std::sqrt(3.0), 1e-6);
  // Outward winding: every corner normal points away from the center.
  for (size_t i = 0; i < cube.positions_m.size(); ++i)
    EXPECT_GT(cube.normals[i].dot(cube.positions_m[i]), 0.5f) << "vertex " << i;
  EXPECT_FALSE(cube.IsTextured());
  EXPECT_NO_THROW(cube.CheckConsistent());
}

TEST(MeshTest, TransformMovesPointsAndRotatesNormals) {
  Mesh cube = UnitCube();
  Eigen::Affine3f t = Eigen::Affine3f::Identity();
  t.translate(Eigen::Vector3f(1, 2, 3)).rotate(Eigen::AngleAxisf(0.7f, Eigen::Vector3f::UnitZ()));
  const Mesh original = cube;
  cube.Transform(t);
  for (size_t i = 0; i < cube.positions_m.size(); ++i) {
    EXPECT_TRUE(cube.positions_m[i].isApprox(t * original.positions_m[i], 1e-6f));
    EXPECT_TRUE(cube.normals[i].isApprox(t.linear() * original.normals[i], 1e-5f));
  }
  EXPECT_NEAR(cube.DiameterM(), original.DiameterM(), 1e-5);
}

TEST(MeshTest, InconsistentMeshesAreRejected) {
  Mesh cube = UnitCube();
  cube.triangles.push_back({0, 1, 99});
  cube.triangle_materials.push_back(0);
  EXPECT_THROW(cube.CheckConsistent(), CheckError);
  Mesh no_materials = UnitCube();
  no_materials.materials.clear();
  EXPECT_THROW(no_materials.CheckConsistent(), CheckError);
}

}  // namespace
}  // namespace posebench
