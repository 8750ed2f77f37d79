#include "sim/physics/bullet_world.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "sim/shapes/procedural_objects.h"
#include "tests/support/test_support.h"

namespace posebench::sim {
namespace {

constexpr int kTexturePx = 64;  // physics needs no texture detail
constexpr double kMmM = 0.001;
constexpr double kDegRad = 3.14159265358979323846 / 180;

// Procedural objects with their collision models, computed once for the whole binary.
struct Catalog {
  std::vector<ObjectSpec> specs;
  std::vector<PhysicsObject> objects;
};

const Catalog& TenObjects() {
  static const Catalog* catalog = [] {
    auto* c = new Catalog;
    for (int i = 0; i < 10; ++i) {
      c->specs.push_back(MakeObjectSpec(0, i));
      PhysicsObject object;
      object.mesh = std::make_shared<const Mesh>(MakeObjectMesh(c->specs.back(), kTexturePx));
      object.collision =
          std::make_shared<const CollisionModel>(ComputeCollisionModel(*object.mesh));
      object.mass_kg = 0.1 + 0.05 * i;
      c->objects.push_back(object);
    }
    return c;
  }();
  return *catalog;
}

// Lowest vertex of every object's mesh in the world, meters.
double LowestPointM(const std::vector<PhysicsObject>& objects, const std::vector<Pose>& poses) {
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < objects.size(); ++i)
    for (const auto& p : objects[i].mesh->positions_m)
      lowest = std::min(lowest, (poses[i] * p.cast<double>()).z());
  return lowest;
}

// The three physics checks of a settled scene.
void ExpectPhysicallySettled(const std::vector<PhysicsObject>& objects, const Support& support,
                             const SettleOptions& options, const SettleResult& result) {
  std::printf("settled %d retries %d time %.2f s steps %lld penetration %.2f mm\n", result.settled,
              result.retries, result.simulated_time_s, static_cast<long long>(result.steps),
              result.max_penetration_m * 1000);
  ASSERT_TRUE(result.settled);
  ASSERT_EQ(result.world_from_object.size(), objects.size());
  const double surface_z = SupportSurfaceHeightM(support);
  EXPECT_GT(LowestPointM(objects, result.world_from_object), surface_z - 1 * kMmM);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    double lowest = std::numeric_limits<double>::infinity();
    for (const auto& p : objects[i].mesh->positions_m)
      lowest = std::min(lowest, (result.world_from_object[i] * p.cast<double>()).z());
    EXPECT_GT(lowest, surface_z - 1 * kMmM) << "object " << i;
  }
  EXPECT_LT(result.max_penetration_m, 2 * kMmM);
  EXPECT_LT(MaxPenetrationM(objects, support, result.world_from_object, options), 2 * kMmM);
  // One more second of the same world moves nothing: the confirmation the poses come from.
  EXPECT_EQ(options.confirm_time_s, 1.0);
  EXPECT_LE(result.confirm_max_translation_m, 1 * kMmM);
  EXPECT_LE(result.confirm_max_rotation_rad, 1 * kDegRad);
}

TEST(ConvexDecompositionTest, ConvexObjectsKeepOneHullAndMugsGetSeveral) {
  const Catalog& catalog = TenObjects();
  for (std::size_t i = 0; i < catalog.specs.size(); ++i) {
    const CollisionModel& model = *catalog.objects[i].collision;
    std::printf("%s hulls %zu hull %.3g solid %.3g\n", catalog.specs[i].name.c_str(),
                model.hull_vertices_m.size(), model.hull_volume_m3, model.solid_volume_m3);
    const ObjectKind kind = catalog.specs[i].kind;
    if (kind == ObjectKind::kBox || kind == ObjectKind::kCan) {
      EXPECT_EQ(model.hull_vertices_m.size(), 1u) << catalog.specs[i].name;
    }
    if (kind == ObjectKind::kMug) {
      EXPECT_GT(model.hull_vertices_m.size(), 1u) << catalog.specs[i].name;
      // The hulls hold about the solid, far less than the mug's full hull with its cavity.
      EXPECT_LT(model.hull_volume_m3, 1.35 * model.solid_volume_m3) << catalog.specs[i].name;
      // Against its single hull, which fills the cavity.
      ConvexDecompositionOptions one_hull;
      one_hull.max_hulls = 1;
      EXPECT_GT(ComputeCollisionModel(*catalog.objects[i].mesh, one_hull).hull_volume_m3,
                2 * model.solid_volume_m3);
    }
  }
}

TEST(ConvexDecompositionTest, MugInsideIsNotSolid) {
  const Catalog& catalog = TenObjects();
  const ObjectSpec& spec = catalog.specs[4];
  ASSERT_EQ(spec.kind, ObjectKind::kMug);
  const CollisionModel& model = *catalog.objects[4].collision;
  const Eigen::AlignedBox3f box = catalog.objects[4].mesh->BoundingBox();
  const double axis_x = box.min().x() + spec.radius_m;
  // Points on the axis from just above the bottom to the rim are empty; the wall is solid.
  // (Points off the cut planes, which fall on hull faces.)
  for (const double f : {0.23, 0.53, 0.83}) {
    const double z = box.min().z() + f * spec.height_m;
    EXPECT_FALSE(CollisionModelContains(model, Eigen::Vector3d(axis_x, 0, z))) << f;
    EXPECT_FALSE(CollisionModelContains(model, Eigen::Vector3d(axis_x + 0.6 * spec.radius_m, 0, z)))
        << f;
    EXPECT_TRUE(CollisionModelContains(
        model, Eigen::Vector3d(axis_x + 0.0031, -(spec.radius_m - spec.wall_m / 2), z)))
        << f;
  }
  EXPECT_TRUE(CollisionModelContains(
      model, Eigen::Vector3d(axis_x + 0.0031, 0.0017, box.min().z() + 0.003)));
}

std::vector<PhysicsObject> Subset(int count) {
  const Catalog& catalog = TenObjects();
  return std::vector<PhysicsObject>(catalog.objects.begin(), catalog.objects.begin() + count);
}

TEST(SettleTest, TenObjectsOnATableRestPhysically) {
  const std::vector<PhysicsObject> objects = Subset(10);
  const Support support;
  DropRegion region;
  const SettleOptions options;
  const SettleResult result = SettleObjects(objects, support, region, options, 7);
  // A fresh world started from the exported poses (no contact history) stays put too.
  const std::vector<Pose> later =
      SimulateFurther(objects, support, result.world_from_object, 1.0, options);
  for (std::size_t i = 0; i < objects.size() && result.settled; ++i) {
    EXPECT_LT(result.world_from_object[i].TranslationDistanceTo(later[i]), 1 * kMmM) << i;
    EXPECT_LT(result.world_from_object[i].RotationAngleTo(later[i]), 1 * kDegRad) << i;
  }
  ExpectPhysicallySettled(objects, support, options, result);
}

TEST(SettleTest, TenCopiesInABinRestPhysically) {
  // Ten copies of one can (one mesh, so one collision model) dropped into a bin on the table.
  const PhysicsObject can = TenObjects().objects[1];
  const std::vector<PhysicsObject> objects(10, can);
  Support support;
  support.kind = Support::Kind::kTableAndBin;
  support.world_from_bin =
      Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, support.wall_thickness_m));
  DropRegion region;
  region.xy_m = Eigen::AlignedBox2d(Eigen::Vector2d(-0.14, -0.09), Eigen::Vector2d(0.14, 0.09));
  region.drop_interval_s = 0.15;
  const SettleOptions options;
  const SettleResult result = SettleObjects(objects, support, region, options, 3);
  ExpectPhysicallySettled(objects, support, options, result);
  // Every can ended inside the bin's walls.
  for (const Pose& pose : result.world_from_object) {
    EXPECT_LT(std::abs(pose.translation().x()), support.bin_inner_size_m.x() / 2);
    EXPECT_LT(std::abs(pose.translation().y()), support.bin_inner_size_m.y() / 2);
  }
}

TEST(SettleTest, SameSeedSamePosesBitForBit) {
  const std::vector<PhysicsObject> objects = Subset(5);
  const Support support;
  const DropRegion region;
  SettleOptions options;
  options.max_time_s = 3;
  options.max_retries = 0;
  const SettleResult a = SettleObjects(objects, support, region, options, 11);
  const SettleResult b = SettleObjects(objects, support, region, options, 11);
  const SettleResult c = SettleObjects(objects, support, region, options, 1011);
  ASSERT_EQ(a.world_from_object.size(), b.world_from_object.size());
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.seed_used, b.seed_used);
  bool any_differs_from_c = false;
  for (std::size_t i = 0; i < a.world_from_object.size(); ++i) {
    EXPECT_EQ(a.world_from_object[i].ToMatrix(), b.world_from_object[i].ToMatrix()) << i;
    if (a.world_from_object[i].TranslationDistanceTo(c.world_from_object[i]) > 1e-3)
      any_differs_from_c = true;
  }
  EXPECT_TRUE(any_differs_from_c);
}

TEST(SettleTest, TimeoutIsRetriedWithTheNextSeedAndRecorded) {
  const std::vector<PhysicsObject> objects = Subset(2);
  SettleOptions options;
  options.max_time_s = 0.05;  // far too short to fall and come to rest
  options.max_retries = 2;
  const SettleResult result = SettleObjects(objects, Support(), DropRegion(), options, 40);
  EXPECT_FALSE(result.settled);
  EXPECT_EQ(result.retries, 2);
  EXPECT_EQ(result.seed_used, 42u);
  EXPECT_EQ(result.world_from_object.size(), 2u);
  EXPECT_NEAR(result.simulated_time_s, 0.05, options.time_step_s);
  // Each of the three attempts says why it was given up.
  ASSERT_EQ(result.failed_attempts.size(), 3u);
  EXPECT_EQ(result.failed_attempts[0].rfind("seed 40: not at rest after 0.05", 0), 0u)
      << result.failed_attempts[0];
  EXPECT_EQ(result.failed_attempts[2].rfind("seed 42: ", 0), 0u) << result.failed_attempts[2];
}

TEST(SettleTest, RestIsConfirmedByOneMoreSecondOfTheSameWorld) {
  const std::vector<PhysicsObject> objects = Subset(3);
  SettleOptions options;
  options.max_time_s = 4;
  options.max_retries = 0;
  const SettleResult confirmed = SettleObjects(objects, Support(), DropRegion(), options, 5);
  ASSERT_TRUE(confirmed.settled) << confirmed.failed_attempts.front();
  EXPECT_LE(confirmed.confirm_max_translation_m, options.confirm_max_translation_m);
  EXPECT_LE(confirmed.confirm_max_rotation_rad, options.confirm_max_rotation_rad);
  // Limits no resting body can meet (objects in contact jitter by more than 1 nm): every
  // confirmation fails, the attempt times out and says why.
  options.confirm_max_translation_m = 1e-12;
  options.confirm_max_rotation_rad = 1e-12;
  const SettleResult never = SettleObjects(objects, Support(), DropRegion(), options, 5);
  EXPECT_FALSE(never.settled);
  EXPECT_GE(never.failed_confirmations, 1);
  ASSERT_EQ(never.failed_attempts.size(), 1u);
  EXPECT_NE(never.failed_attempts[0].find("s confirmation)"), std::string::npos)
      << never.failed_attempts[0];
  // Without confirmation the attempt ends at the first rest, earlier than with it.
  options.confirm_time_s = 0;
  const SettleResult unconfirmed = SettleObjects(objects, Support(), DropRegion(), options, 5);
  ASSERT_TRUE(unconfirmed.settled);
  EXPECT_LT(unconfirmed.simulated_time_s, confirmed.simulated_time_s);
}

TEST(SettleTest, SmallObjectDroppedIntoAMugRestsInside) {
  const Catalog& catalog = TenObjects();
  const ObjectSpec& mug_spec = catalog.specs[4];
  PhysicsObject mug = catalog.objects[4];
  mug.mass_kg = 0.3;
  const Eigen::AlignedBox3f mug_box = mug.mesh->BoundingBox();
  // Upright on the table at the origin.
  mug.world_from_object_initial =
      Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -mug_box.min().z() + 0.001));
  const double axis_x = mug_box.min().x() + mug_spec.radius_m;
  // A 2 cm cube (a sugar lump) above the mug's axis.
  auto cube = std::make_shared<CollisionModel>();
  std::vector<Eigen::Vector3d> corners;
  for (int k = 0; k < 8; ++k)
    corners.emplace_back(k & 1 ? 0.01 : -0.01, k & 2 ? 0.01 : -0.01, k & 4 ? 0.01 : -0.01);
  cube->hull_vertices_m.push_back(corners);
  PhysicsObject lump;
  lump.collision = cube;
  lump.mass_kg = 0.01;
  lump.world_from_object_initial =
      Pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
           Eigen::Vector3d(axis_x, 0, 0.2));
  const std::vector<PhysicsObject> objects = {mug, lump};
  const SettleResult result = SettleObjects(objects, Support(), DropRegion(), SettleOptions(), 5);
  ASSERT_TRUE(result.settled);
  const Pose& world_from_mug = result.world_from_object[0];
  const Eigen::Vector3d lump_in_mug =
      world_from_mug.Inverse() * result.world_from_object[1].translation();
  // Inside the cavity: within the inner radius of the axis and below the rim.
  EXPECT_LT(std::hypot(lump_in_mug.x() - axis_x, lump_in_mug.y()),
            mug_spec.radius_m - mug_spec.wall_m);
  EXPECT_LT(lump_in_mug.z(), mug_box.max().z() - 0.01);
  EXPECT_GT(result.world_from_object[1].translation().z(), 0.01);  // resting on the mug's floor
}

TEST(OptionsTest, BadOptionsThrowInputErrorNamingTheField) {
  const auto expect_field = [](const auto& options, const std::string& field) {
    try {
      options.Check();
      ADD_FAILURE() << "no error for " << field;
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find(field), std::string::npos) << error.what();
    }
  };
  SettleOptions settle;
  settle.time_step_s = 0;
  expect_field(settle, "time_step_s");
  settle = SettleOptions();
  settle.rest_duration_s = -1;
  expect_field(settle, "rest_duration_s");
  settle = SettleOptions();
  settle.max_retries = -1;
  expect_field(settle, "max_retries");
  settle = SettleOptions();
  settle.max_time_s = std::nan("");
  expect_field(settle, "max_time_s");
  DropRegion region;
  region.max_height_m = region.min_height_m - 0.01;
  expect_field(region, "max_height_m");
  Support support;
  support.kind = Support::Kind::kBin;
  support.wall_thickness_m = 0;
  expect_field(support, "wall_thickness_m");
  ConvexDecompositionOptions decomposition;
  decomposition.max_hulls = 0;
  expect_field(decomposition, "max_hulls");
  // SettleObjects checks before doing anything.
  settle = SettleOptions();
  settle.rest_linear_speed_mps = -1;
  EXPECT_THROW(SettleObjects(Subset(1), Support(), DropRegion(), settle, 0), InputError);
}

TEST(SupportTest, SupportMeshIsTheCollidingBoxesWithUvsAndTexture) {
  Support support;
  support.kind = Support::Kind::kTableAndBin;
  support.world_from_bin = Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0.01));
  const Mesh mesh = MakeSupportMesh(support, 64);
  EXPECT_EQ(mesh.triangles.size(), 6u * 12);  // table + floor + four walls
  EXPECT_EQ(mesh.uvs.size(), mesh.positions_m.size());
  EXPECT_TRUE(mesh.IsTextured());
  const Eigen::AlignedBox3f box = mesh.BoundingBox();
  EXPECT_NEAR(box.max().z(), 0.01 + support.bin_inner_size_m.z(), 1e-6);
  EXPECT_NEAR(box.max().x(), 0.6, 1e-6);
  EXPECT_NEAR(SupportSurfaceHeightM(support), 0.01, 1e-12);
  // A point resting on the bin floor is at the surface height.
  EXPECT_DOUBLE_EQ(SupportSurfaceHeightM(Support()), 0.0);
}

}  // namespace
}  // namespace posebench::sim
