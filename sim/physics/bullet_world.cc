#include "sim/physics/bullet_world.h"

#include <LinearMath/btConvexHullComputer.h>
#include <LinearMath/btScalar.h>
#include <btBulletCollisionCommon.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <utility>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/random.h"
#include "sim/physics/convex_decomposition_internal.h"
#include "sim/shapes/option_checks.h"

namespace posebench::sim {

std::string BulletVersionString() {
  const int version = btGetVersion();  // e.g. 324 for 3.24
  return std::to_string(version / 100) + "." + std::to_string(version % 100);
}

namespace internal {

// ---------------------------------------------------------------------------------------------
// Convex hulls from Bullet's hull computer (the convex decomposition uses them too).

Hull ComputeHull(const std::vector<Eigen::Vector3d>& points, double shrink_m,
                 double* applied_shrink_m) {
  Hull hull;
  if (applied_shrink_m) *applied_shrink_m = 0;
  if (points.size() < 4) return hull;
  btConvexHullComputer computer;
  const btScalar applied = computer.compute(
      points.front().data(), sizeof(Eigen::Vector3d), static_cast<int>(points.size()),
      static_cast<btScalar>(shrink_m), static_cast<btScalar>(0.3));
  if (applied_shrink_m) *applied_shrink_m = std::max(0.0, static_cast<double>(applied));
  for (int i = 0; i < computer.vertices.size(); ++i) {
    const btVector3& v = computer.vertices[i];
    hull.vertices.emplace_back(v.x(), v.y(), v.z());
  }
  for (int f = 0; f < computer.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &computer.edges[computer.faces[f]];
    const btConvexHullComputer::Edge* edge = first;
    std::vector<int> face;
    do {
      face.push_back(edge->getTargetVertex());
      edge = edge->getNextEdgeOfFace();
    } while (edge != first && face.size() <= hull.vertices.size());
    if (face.size() >= 3) hull.faces.push_back(std::move(face));
  }
  return hull;
}

}  // namespace internal

namespace {

using internal::CheckPositive;
using internal::ComputeHull;
using internal::Hull;
using internal::HullMoments;
using internal::Moments;
using internal::ShrinkHull;
using internal::ShrunkHull;
using internal::ThrowField;

constexpr double kPi = 3.14159265358979323846;
// An object this far below the support surface has fallen off: the attempt fails.
constexpr double kFellOffDepthM = 0.1;
constexpr int kSupportUserIndex = -1;
constexpr double kSupportFriction = 0.6;
// Bullet keeps a box's outer size whatever its margin; this one suits GJK against small hulls.
constexpr double kSupportMarginM = 0.002;

// ---------------------------------------------------------------------------------------------
// Randomness from raw std::mt19937_64 output (the standard distributions differ by library).

// Uniform01, UniformIn and RandomRotation come from core/random.h.

}  // namespace

// ---------------------------------------------------------------------------------------------
// Options

void DropRegion::Check() const {
  if (xy_m.isEmpty() || !xy_m.min().allFinite() || !xy_m.max().allFinite())
    ThrowField("xy_m", "must be a non-empty box");
  if (!(min_height_m >= 0) || !std::isfinite(min_height_m))
    ThrowField("min_height_m", "must be >= 0");
  if (!(max_height_m >= min_height_m) || !std::isfinite(max_height_m))
    ThrowField("max_height_m", "must be >= min_height_m");
  if (one_after_another) CheckPositive("drop_interval_s", drop_interval_s);
}

void SettleOptions::Check() const {
  CheckPositive("time_step_s", time_step_s);
  if (time_step_s > 0.05) ThrowField("time_step_s", "must be at most 0.05 s");
  CheckPositive("rest_linear_speed_mps", rest_linear_speed_mps);
  CheckPositive("rest_angular_speed_radps", rest_angular_speed_radps);
  if (!(rest_duration_s >= 0) || !std::isfinite(rest_duration_s))
    ThrowField("rest_duration_s", "must be >= 0");
  CheckPositive("max_time_s", max_time_s);
  if (max_retries < 0) ThrowField("max_retries", "must be >= 0");
  if (!(confirm_time_s >= 0) || !std::isfinite(confirm_time_s))
    ThrowField("confirm_time_s", "must be >= 0");
  CheckPositive("confirm_max_translation_m", confirm_max_translation_m);
  CheckPositive("confirm_max_rotation_rad", confirm_max_rotation_rad);
}

// ---------------------------------------------------------------------------------------------
// The Bullet world

namespace {

btVector3 ToBt(const Eigen::Vector3d& v) {
  return btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()),
                   static_cast<btScalar>(v.z()));
}

btTransform ToBt(const Pose& pose) {
  const Eigen::Quaterniond& q = pose.rotation();
  return btTransform(btQuaternion(static_cast<btScalar>(q.x()), static_cast<btScalar>(q.y()),
                                  static_cast<btScalar>(q.z()), static_cast<btScalar>(q.w())),
                     ToBt(pose.translation()));
}

Pose FromBt(const btTransform& transform) {
  const btQuaternion q = transform.getRotation();
  const btVector3& t = transform.getOrigin();
  return Pose(Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()), Eigen::Vector3d(t.x(), t.y(), t.z()));
}

// A body type: shape in the principal frame of inertia, shared by objects with the same model.
struct BodyShape {
  std::vector<std::unique_ptr<btCollisionShape>> owned;  // the hulls (and compound), owned
  btCollisionShape* shape = nullptr;
  Pose object_from_body;
  Eigen::Vector3d inertia_per_kg = Eigen::Vector3d::Zero();  // principal moments / mass
  std::vector<Eigen::Vector3d> vertices_in_object;           // hull vertices, for AABBs
  double min_extent_m = 0;
};

std::unique_ptr<BodyShape> MakeBodyShape(const CollisionModel& model) {
  auto body = std::make_unique<BodyShape>();
  Moments total;
  std::vector<Hull> hulls;
  for (const auto& vertices : model.hull_vertices_m) {
    hulls.push_back(ComputeHull(vertices));
    const Moments m = HullMoments(hulls.back());
    total.volume += m.volume;
    total.first += m.first;
    total.second += m.second;
    body->vertices_in_object.insert(body->vertices_in_object.end(), vertices.begin(),
                                    vertices.end());
  }
  POSEBENCH_CHECK(total.volume > 0) << "collision model without volume";
  const Eigen::Vector3d com = total.first / total.volume;
  const Eigen::Matrix3d covariance = total.second / total.volume - com * com.transpose();
  const Eigen::Matrix3d inertia =
      covariance.trace() * Eigen::Matrix3d::Identity() - covariance;  // per unit mass
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(inertia);
  Eigen::Matrix3d axes = solver.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  body->object_from_body = Pose(axes, com);
  body->inertia_per_kg = solver.eigenvalues().cwiseMax(1e-9);
  const Pose body_from_object = body->object_from_body.Inverse();

  Eigen::AlignedBox3d box;
  for (const auto& v : body->vertices_in_object) box.extend(v);
  body->min_extent_m = box.sizes().minCoeff();

  auto compound = std::make_unique<btCompoundShape>(/*enableDynamicAabbTree=*/true,
                                                    static_cast<int>(hulls.size()));
  // The shrunk hulls of the model, or of hull_vertices_m by the default margin (a hand-made model).
  std::vector<ShrunkHull> shrunk;
  const bool has_shrunk = model.shrunk_hull_vertices_m.size() == model.hull_vertices_m.size() &&
                          model.hull_margins_m.size() == model.hull_vertices_m.size();
  for (std::size_t h = 0; h < model.hull_vertices_m.size(); ++h) {
    shrunk.push_back(has_shrunk
                         ? ShrunkHull{model.shrunk_hull_vertices_m[h], model.hull_margins_m[h]}
                         : ShrinkHull(model.hull_vertices_m[h],
                                      ConvexDecompositionOptions().collision_margin_m));
  }
  for (std::size_t h = 0; h < shrunk.size(); ++h) {
    auto hull_shape = std::make_unique<btConvexHullShape>();
    for (const auto& v : shrunk[h].vertices)
      hull_shape->addPoint(ToBt(body_from_object * v), false);
    hull_shape->recalcLocalAabb();
    hull_shape->setMargin(static_cast<btScalar>(shrunk[h].margin_m));
    hull_shape->initializePolyhedralFeatures();
    compound->addChildShape(btTransform::getIdentity(), hull_shape.get());
    body->owned.push_back(std::move(hull_shape));
  }
  if (hulls.size() == 1) {
    body->shape = body->owned.front().get();
  } else {
    body->shape = compound.get();
    body->owned.push_back(std::move(compound));
  }
  return body;
}

// Bullet puts a body to sleep once it has stayed below its sleeping speeds (our rest speeds)
// this long; its default is 2 s. The value is a process-wide Bullet global, so it is set once,
// before the first world, and never differs between worlds.
constexpr double kSleepAfterS = 0.5;

void SetBulletSleepTime() {
  static std::once_flag once;
  std::call_once(once, [] { gDeactivationTime = static_cast<btScalar>(kSleepAfterS); });
}

class World {
 public:
  explicit World(const SettleOptions& options)
      : dispatcher_(&configuration_),
        world_(&dispatcher_, &broadphase_, &solver_, &configuration_),
        options_(options) {
    SetBulletSleepTime();
    world_.setGravity(btVector3(0, 0, static_cast<btScalar>(-9.81)));
    solver_.setRandSeed(0);
    btContactSolverInfo& info = world_.getSolverInfo();
    // 20 iterations and two friction directions per contact: with Bullet's defaults (10, one
    // direction) leaning objects crept at a few mm/s and piles missed the rest test for seconds.
    info.m_numIterations = 20;
    info.m_solverMode |=
        SOLVER_USE_2_FRICTION_DIRECTIONS | SOLVER_ENABLE_FRICTION_DIRECTION_CACHING;
    info.m_splitImpulse = 1;
    // Push resting contacts apart without adding energy for any penetration beyond 0.5 mm.
    info.m_splitImpulsePenetrationThreshold = static_cast<btScalar>(-0.0005);
  }
  ~World() {
    for (int i = world_.getNumCollisionObjects() - 1; i >= 0; --i)
      world_.removeCollisionObject(world_.getCollisionObjectArray()[i]);
  }

  void AddSupport(const Support& support) {
    auto compound = std::make_unique<btCompoundShape>();
    for (const SupportBox& box : SupportBoxes(support)) {
      auto shape = std::make_unique<btBoxShape>(ToBt(box.half_extents_m));
      shape->setMargin(static_cast<btScalar>(kSupportMarginM));
      shape->initializePolyhedralFeatures();  // full contact manifolds against the table
      compound->addChildShape(ToBt(box.world_from_box), shape.get());
      support_shapes_.push_back(std::move(shape));
    }
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, compound.get());
    // Bullet multiplies the two frictions of a contact; square roots make that the geometric
    // mean, so an object of friction 0.6 on the table (0.6) gets 0.6, not 0.36.
    info.m_friction = static_cast<btScalar>(std::sqrt(kSupportFriction));
    info.m_restitution = 0.1f;
    info.m_rollingFriction = 0.002f;
    info.m_spinningFriction = 0.002f;
    support_body_ = std::make_unique<btRigidBody>(info);
    support_body_->setUserIndex(kSupportUserIndex);
    support_body_->setCollisionFlags(support_body_->getCollisionFlags() |
                                     btCollisionObject::CF_HAS_FRICTION_ANCHOR);
    support_shapes_.push_back(std::move(compound));
    world_.addRigidBody(support_body_.get());
  }

  // Adds object `index` (its body frame at world_from_body) and returns the body.
  btRigidBody* AddObject(int index, const PhysicsObject& object, const BodyShape& shape,
                         const Pose& world_from_body, bool never_sleep) {
    const btScalar mass = static_cast<btScalar>(object.mass_kg);
    btRigidBody::btRigidBodyConstructionInfo info(
        mass, nullptr, shape.shape, ToBt(Eigen::Vector3d(object.mass_kg * shape.inertia_per_kg)));
    info.m_startWorldTransform = ToBt(world_from_body);
    info.m_friction = static_cast<btScalar>(std::sqrt(object.friction));
    info.m_restitution = static_cast<btScalar>(object.restitution);
    // Rolling and spinning friction stop cans and bottles from rolling forever.
    info.m_rollingFriction = 0.002f;
    info.m_spinningFriction = 0.002f;
    info.m_linearDamping = 0.05f;
    info.m_angularDamping = 0.1f;
    info.m_linearSleepingThreshold = static_cast<btScalar>(options_.rest_linear_speed_mps);
    info.m_angularSleepingThreshold = static_cast<btScalar>(options_.rest_angular_speed_radps);
    auto body = std::make_unique<btRigidBody>(info);
    body->setUserIndex(index);
    // Continuous collision for fast small objects (falling into a mug's thin wall).
    body->setCcdMotionThreshold(static_cast<btScalar>(0.25 * shape.min_extent_m));
    body->setCcdSweptSphereRadius(static_cast<btScalar>(0.2 * shape.min_extent_m));
    // Friction anchors: a contact point inside the friction cone keeps its place instead of
    // being replaced by the newest one, so static friction holds. Without them leaning objects
    // in piles crept 1-2 mm per second for ever: the rest confirmation failed in 8 of 20
    // tabletop_clutter arrangements (seed 1), with them in none.
    body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_HAS_FRICTION_ANCHOR);
    if (never_sleep) body->setActivationState(DISABLE_DEACTIVATION);
    world_.addRigidBody(body.get());
    bodies_.push_back(std::move(body));
    return bodies_.back().get();
  }

  void Step() {
    world_.stepSimulation(static_cast<btScalar>(options_.time_step_s), 1,
                          static_cast<btScalar>(options_.time_step_s));
  }

  // Deepest contact among current overlaps (runs collision detection on the current poses).
  double MaxPenetrationM(bool include_support) {
    world_.performDiscreteCollisionDetection();
    double deepest = 0;
    for (int m = 0; m < dispatcher_.getNumManifolds(); ++m) {
      const btPersistentManifold* manifold = dispatcher_.getManifoldByIndexInternal(m);
      const bool support_pair = manifold->getBody0()->getUserIndex() == kSupportUserIndex ||
                                manifold->getBody1()->getUserIndex() == kSupportUserIndex;
      if (support_pair && !include_support) continue;
      for (int c = 0; c < manifold->getNumContacts(); ++c)
        deepest =
            std::max(deepest, -static_cast<double>(manifold->getContactPoint(c).getDistance()));
    }
    return deepest;
  }

  const std::vector<std::unique_ptr<btRigidBody>>& bodies() const { return bodies_; }

 private:
  btDefaultCollisionConfiguration configuration_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_;
  SettleOptions options_;
  std::vector<std::unique_ptr<btCollisionShape>> support_shapes_;
  std::unique_ptr<btRigidBody> support_body_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
};

// Body shapes of the objects, one per distinct collision model (or mesh) in the list.
struct PreparedObjects {
  std::vector<std::unique_ptr<BodyShape>> shapes;
  std::vector<const BodyShape*> of_object;
};

PreparedObjects Prepare(const std::vector<PhysicsObject>& objects) {
  PreparedObjects prepared;
  std::map<const void*, const BodyShape*> by_source;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const PhysicsObject& object = objects[i];
    POSEBENCH_CHECK(object.mesh || object.collision) << "object " << i << " has no mesh";
    POSEBENCH_CHECK(object.mass_kg > 0) << "object " << i << " mass_kg " << object.mass_kg;
    const void* source = object.collision ? static_cast<const void*>(object.collision.get())
                                          : static_cast<const void*>(object.mesh.get());
    auto it = by_source.find(source);
    if (it == by_source.end()) {
      const CollisionModel model =
          object.collision ? *object.collision : ComputeCollisionModel(*object.mesh);
      prepared.shapes.push_back(MakeBodyShape(model));
      it = by_source.emplace(source, prepared.shapes.back().get()).first;
    }
    prepared.of_object.push_back(it->second);
  }
  return prepared;
}

Eigen::AlignedBox3d WorldBox(const BodyShape& shape, const Pose& world_from_object) {
  Eigen::AlignedBox3d box;
  for (const auto& v : shape.vertices_in_object) box.extend(world_from_object * v);
  return box;
}

Eigen::AlignedBox3d BodyAabb(const btRigidBody& body) {
  btVector3 lo, hi;
  body.getAabb(lo, hi);
  return Eigen::AlignedBox3d(Eigen::Vector3d(lo.x(), lo.y(), lo.z()),
                             Eigen::Vector3d(hi.x(), hi.y(), hi.z()));
}

std::vector<Pose> ObjectPoses(const World& world, const PreparedObjects& prepared) {
  std::vector<Pose> poses;
  for (std::size_t i = 0; i < world.bodies().size(); ++i)
    poses.push_back(FromBt(world.bodies()[i]->getWorldTransform()) *
                    prepared.of_object[i]->object_from_body.Inverse());
  return poses;
}

// Adds every object at world_from_object (object frames) to a world holding only the support.
void AddObjectsAt(World& world, const std::vector<PhysicsObject>& objects,
                  const PreparedObjects& prepared, const std::vector<Pose>& world_from_object,
                  bool never_sleep) {
  for (std::size_t i = 0; i < objects.size(); ++i)
    world.AddObject(static_cast<int>(i), objects[i], *prepared.of_object[i],
                    world_from_object[i] * prepared.of_object[i]->object_from_body, never_sleep);
}

// Speeds for the rest test are pose changes over this interval, seconds.
constexpr double kRestSampleS = 0.05;

// Places drawn for a dropped object before it is raised above the obstacles instead.
constexpr int kFreePlaceDraws = 300;

// A drop pose for object i: random (or given) orientation and position, raised until its box
// is clear of every body already in the world and of the support's walls.
Pose DropPose(const PhysicsObject& object, const BodyShape& shape, const Support& support,
              const DropRegion& region, const World& world, std::mt19937_64& rng) {
  std::vector<Eigen::AlignedBox3d> obstacles;
  for (const auto& body : world.bodies()) obstacles.push_back(BodyAabb(*body));
  for (const SupportBox& box : SupportBoxes(support)) {
    Eigen::AlignedBox3d b;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner((k & 1 ? 1 : -1) * box.half_extents_m.x(),
                                   (k & 2 ? 1 : -1) * box.half_extents_m.y(),
                                   (k & 4 ? 1 : -1) * box.half_extents_m.z());
      b.extend(box.world_from_box * corner);
    }
    obstacles.push_back(b);
  }
  constexpr double kClearanceM = 0.002;
  const auto padded_box = [&](const Pose& world_from_object) {
    Eigen::AlignedBox3d mine = WorldBox(shape, world_from_object);
    mine.min().array() -= kClearanceM;
    mine.max().array() += kClearanceM;
    return mine;
  };
  const auto clear = [&](const Pose& world_from_object) {
    const Eigen::AlignedBox3d mine = padded_box(world_from_object);
    for (const auto& other : obstacles)
      if (mine.intersects(other)) return false;
    return true;
  };

  Pose world_from_object;
  if (object.world_from_object_initial) {
    world_from_object = *object.world_from_object_initial;
  } else {
    const Eigen::Quaterniond rotation =
        region.random_orientation ? RandomRotation(rng)
                                  : Eigen::Quaterniond(Eigen::AngleAxisd(UniformIn(rng, 0, 2 * kPi),
                                                                         Eigen::Vector3d::UnitZ()));
    const double height = UniformIn(rng, region.min_height_m, region.max_height_m);
    const Pose rotated(rotation, Eigen::Vector3d::Zero());
    const double z = SupportSurfaceHeightM(support) + height - WorldBox(shape, rotated).min().z();
    // A free place in the region at the drawn height first: raising the object above whatever
    // is in the way (the last resort) builds towers, or drops it from high above objects that
    // are still falling, and such drops scatter the pile off the table.
    for (int k = 0; k < kFreePlaceDraws; ++k) {
      const double x = UniformIn(rng, region.xy_m.min().x(), region.xy_m.max().x());
      const double y = UniformIn(rng, region.xy_m.min().y(), region.xy_m.max().y());
      world_from_object = Pose(rotation, Eigen::Vector3d(x, y, z));
      if (clear(world_from_object)) break;
    }
  }
  for (int pass = 0; pass < 1000; ++pass) {
    const Eigen::AlignedBox3d mine = padded_box(world_from_object);
    double raise = 0;
    for (const auto& other : obstacles)
      if (mine.intersects(other)) raise = std::max(raise, other.max().z() - mine.min().z());
    if (raise <= 0) break;
    world_from_object = Pose(world_from_object.rotation(),
                             world_from_object.translation() + Eigen::Vector3d(0, 0, raise + 1e-4));
  }
  return world_from_object;
}

struct Attempt {
  std::vector<Pose> poses;
  std::string failure;  // why it was given up; empty when settled
  double simulated_time_s = 0;
  std::int64_t steps = 0;
  double max_penetration_m = 0;
  bool settled = false;
  double confirm_max_translation_m = 0;
  double confirm_max_rotation_rad = 0;
  int failed_confirmations = 0;
};

// The largest motion of any of the first before.size() entries between two sets of poses, and
// the entry farthest beyond the limits (score = max(translation / limit, rotation / limit)).
struct Motion {
  double max_translation_m = 0;
  double max_rotation_rad = 0;
  int worst_object = -1;  // -1 when nothing moved at all
  double worst_score = 0;
  double worst_translation_m = 0, worst_rotation_rad = 0;  // of worst_object
};

Motion LargestMotion(const std::vector<Pose>& before, const std::vector<Pose>& after,
                     double translation_limit_m, double rotation_limit_rad) {
  Motion motion;
  for (std::size_t i = 0; i < before.size(); ++i) {
    const double t = before[i].TranslationDistanceTo(after[i]);
    const double r = before[i].RotationAngleTo(after[i]);
    motion.max_translation_m = std::max(motion.max_translation_m, t);
    motion.max_rotation_rad = std::max(motion.max_rotation_rad, r);
    const double score = std::max(t / translation_limit_m, r / rotation_limit_rad);
    if (score > motion.worst_score) {
      motion.worst_score = score;
      motion.worst_object = static_cast<int>(i);
      motion.worst_translation_m = t;
      motion.worst_rotation_rad = r;
    }
  }
  return motion;
}

// world_from_body of every body, in double (see the rest test).
std::vector<Pose> BodyPoses(const World& world) {
  std::vector<Pose> poses;
  for (const auto& body : world.bodies()) poses.push_back(FromBt(body->getWorldTransform()));
  return poses;
}

// Deepest contact (m, >= 0) at these object poses, from collision detection in a new world (so
// that measuring leaves the world being simulated untouched).
double PenetrationAt(const std::vector<PhysicsObject>& objects, const PreparedObjects& prepared,
                     const Support& support, const std::vector<Pose>& world_from_object,
                     const SettleOptions& options, bool include_support) {
  World world(options);
  world.AddSupport(support);
  AddObjectsAt(world, objects, prepared, world_from_object, /*never_sleep=*/false);
  return world.MaxPenetrationM(include_support);
}

Attempt RunAttempt(const std::vector<PhysicsObject>& objects, const PreparedObjects& prepared,
                   const Support& support, const DropRegion& region, const SettleOptions& options,
                   std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  World world(options);
  world.AddSupport(support);
  const int n = static_cast<int>(objects.size());
  const std::int64_t interval_steps =
      region.one_after_another
          ? std::max<std::int64_t>(1, std::llround(region.drop_interval_s / options.time_step_s))
          : 0;
  const std::int64_t max_steps = std::llround(options.max_time_s / options.time_step_s);
  const std::int64_t confirm_steps = std::llround(options.confirm_time_s / options.time_step_s);
  const double surface_z = SupportSurfaceHeightM(support);
  Attempt attempt;
  int spawned = 0;
  int fell_off_object = -1;
  std::int64_t step = 0;
  const auto spawn = [&]() {
    const BodyShape& shape = *prepared.of_object[spawned];
    const Pose world_from_object = DropPose(objects[spawned], shape, support, region, world, rng);
    world.AddObject(spawned, objects[spawned], shape, world_from_object * shape.object_from_body,
                    /*never_sleep=*/false);
    ++spawned;
  };
  // Speeds are measured as pose change over each sample interval, not from Bullet's velocities:
  // those spike for single steps in resting piles while nothing moves.
  const std::int64_t sample_steps =
      std::max<std::int64_t>(1, std::llround(kRestSampleS / options.time_step_s));
  const double sample_s = static_cast<double>(sample_steps) * options.time_step_s;
  // Poses in double: Bullet's float quaternions give angles between close rotations (acos of a
  // dot near 1) only to ~7e-4 rad, which is 0.014 rad/s over a sample.
  std::vector<Pose> sampled;  // world_from_body of every body at the last sample
  double rest_s = 0;
  // The body farthest above the rest speeds at the last sample, for the report of a timeout.
  int worst_body = -1;
  double worst_linear_mps = 0, worst_angular_radps = 0;
  // The confirmation under way (confirm_end_step > 0) and the object poses at its start; the
  // motion of the last one that failed, for the report of a timeout.
  std::int64_t confirm_end_step = 0;
  std::vector<Pose> confirm_start_poses;
  Motion failed_motion;
  for (; step < max_steps; ++step) {
    while (spawned < n && (interval_steps == 0 || step >= spawned * interval_steps)) spawn();
    world.Step();
    for (const auto& body : world.bodies())
      if (body->getWorldTransform().getOrigin().z() < surface_z - kFellOffDepthM)
        fell_off_object = body->getUserIndex();
    if (fell_off_object >= 0) break;
    if (confirm_end_step > 0) {
      if (step + 1 < confirm_end_step) continue;
      const Motion motion =
          LargestMotion(confirm_start_poses, ObjectPoses(world, prepared),
                        options.confirm_max_translation_m, options.confirm_max_rotation_rad);
      if (motion.max_translation_m <= options.confirm_max_translation_m &&
          motion.max_rotation_rad <= options.confirm_max_rotation_rad) {
        attempt.settled = true;
        attempt.confirm_max_translation_m = motion.max_translation_m;
        attempt.confirm_max_rotation_rad = motion.max_rotation_rad;
        ++step;
        break;
      }
      // Still moving (creeping, or a pile tipping over slowly): back to the rest test, with
      // sleeping allowed again.
      failed_motion = motion;
      ++attempt.failed_confirmations;
      confirm_end_step = 0;
      for (const auto& body : world.bodies()) body->forceActivationState(ACTIVE_TAG);
      rest_s = 0;
      sampled.clear();
      continue;
    }
    if ((step + 1) % sample_steps != 0) continue;
    std::vector<Pose> now = BodyPoses(world);
    // Speed limits as motion over the sample; bodies added since the last sample are moving.
    const Motion motion = LargestMotion(sampled, now, options.rest_linear_speed_mps * sample_s,
                                        options.rest_angular_speed_radps * sample_s);
    const bool all_rest = sampled.size() == now.size() && motion.worst_score < 1;
    worst_body = motion.worst_object;
    worst_linear_mps = motion.worst_translation_m / sample_s;
    worst_angular_radps = motion.worst_rotation_rad / sample_s;
    sampled = std::move(now);
    rest_s = all_rest ? rest_s + sample_s : 0;
    if (spawned == n && rest_s >= options.rest_duration_s - 1e-9) {
      if (confirm_steps == 0) {
        attempt.settled = true;
        ++step;
        break;
      }
      confirm_start_poses = ObjectPoses(world, prepared);
      confirm_end_step = step + 1 + confirm_steps;
      // Sleeping bodies would pass any confirmation.
      for (const auto& body : world.bodies()) body->forceActivationState(DISABLE_DEACTIVATION);
    }
  }
  attempt.steps = step;
  attempt.simulated_time_s = static_cast<double>(step) * options.time_step_s;
  if (!attempt.settled) {
    std::ostringstream why;
    why << "seed " << seed << ": ";
    if (fell_off_object >= 0) {
      why << "object " << fell_off_object << " fell off the support after "
          << attempt.simulated_time_s << " s";
    } else {
      why << "not at rest after " << attempt.simulated_time_s << " s";
      if (confirm_end_step == 0 && worst_body >= 0) {
        why << " (object " << worst_body << " at " << worst_linear_mps << " m/s, "
            << worst_angular_radps << " rad/s)";
      } else if (failed_motion.worst_object >= 0) {
        // Timed out during a confirmation, or in a rest test after a failed one.
        why << " (object " << failed_motion.worst_object << " moved "
            << failed_motion.max_translation_m * 1000 << " mm, "
            << failed_motion.max_rotation_rad * 180 / kPi << " deg in the last "
            << options.confirm_time_s << " s confirmation)";
      }
    }
    attempt.failure = why.str();
  }
  while (spawned < n) spawn();  // a timed-out attempt still returns a pose for every object
  attempt.poses = attempt.settled && confirm_steps > 0 ? std::move(confirm_start_poses)
                                                       : ObjectPoses(world, prepared);
  attempt.max_penetration_m =
      PenetrationAt(objects, prepared, support, attempt.poses, options, /*include_support=*/false);
  return attempt;
}

void CheckPoses(const std::vector<PhysicsObject>& objects, const std::vector<Pose>& poses) {
  POSEBENCH_CHECK(objects.size() == poses.size())
      << objects.size() << " objects but " << poses.size() << " poses";
}

}  // namespace

SettleResult SettleObjects(const std::vector<PhysicsObject>& objects, const Support& support,
                           const DropRegion& region, const SettleOptions& options,
                           std::uint64_t seed) {
  options.Check();
  support.Check();
  region.Check();
  const PreparedObjects prepared = Prepare(objects);
  SettleResult result;
  for (int attempt_index = 0; attempt_index <= options.max_retries; ++attempt_index) {
    const std::uint64_t attempt_seed = seed + static_cast<std::uint64_t>(attempt_index);
    Attempt attempt = RunAttempt(objects, prepared, support, region, options, attempt_seed);
    result.world_from_object = std::move(attempt.poses);
    result.retries = attempt_index;
    result.seed_used = attempt_seed;
    result.simulated_time_s = attempt.simulated_time_s;
    result.steps = attempt.steps;
    result.max_penetration_m = attempt.max_penetration_m;
    result.settled = attempt.settled;
    result.confirm_max_translation_m = attempt.confirm_max_translation_m;
    result.confirm_max_rotation_rad = attempt.confirm_max_rotation_rad;
    result.failed_confirmations = attempt.failed_confirmations;
    if (attempt.settled) break;
    result.failed_attempts.push_back(attempt.failure);
  }
  return result;
}

double MaxPenetrationM(const std::vector<PhysicsObject>& objects, const Support& support,
                       const std::vector<Pose>& world_from_object, const SettleOptions& options,
                       bool include_support) {
  options.Check();
  support.Check();
  CheckPoses(objects, world_from_object);
  return PenetrationAt(objects, Prepare(objects), support, world_from_object, options,
                       include_support);
}

std::vector<Pose> SimulateFurther(const std::vector<PhysicsObject>& objects, const Support& support,
                                  const std::vector<Pose>& world_from_object, double duration_s,
                                  const SettleOptions& options) {
  options.Check();
  support.Check();
  CheckPoses(objects, world_from_object);
  if (!(duration_s >= 0)) ThrowField("duration_s", "must be >= 0");
  const PreparedObjects prepared = Prepare(objects);
  World world(options);
  world.AddSupport(support);
  AddObjectsAt(world, objects, prepared, world_from_object, /*never_sleep=*/true);
  const std::int64_t steps = std::llround(duration_s / options.time_step_s);
  for (std::int64_t s = 0; s < steps; ++s) world.Step();
  return ObjectPoses(world, prepared);
}

double SleepingWorldCpuSeconds(const std::vector<PhysicsObject>& objects, const Support& support,
                               const std::vector<Pose>& world_from_object, std::int64_t steps,
                               const SettleOptions& options) {
  options.Check();
  support.Check();
  CheckPoses(objects, world_from_object);
  const PreparedObjects prepared = Prepare(objects);
  World world(options);
  world.AddSupport(support);
  AddObjectsAt(world, objects, prepared, world_from_object, /*never_sleep=*/false);
  for (const auto& body : world.bodies()) body->forceActivationState(ISLAND_SLEEPING);
  const std::clock_t start = std::clock();
  for (std::int64_t s = 0; s < steps; ++s) world.Step();
  return static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
}

}  // namespace posebench::sim
