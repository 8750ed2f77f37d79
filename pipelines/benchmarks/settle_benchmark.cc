#include "pipelines/benchmarks/settle_benchmark.h"

#include <algorithm>
#include <ctime>
#include <iomanip>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/util.h"
#include "sim/physics/bullet_world.h"
#include "sim/shapes/procedural_objects.h"

namespace posebench::pipelines {

using sim::BulletVersionString;
using sim::CollisionModel;
using sim::ComputeCollisionModel;
using sim::DropRegion;
using sim::MakeObjectMesh;
using sim::MakeObjectSpec;
using sim::ObjectSpec;
using sim::PhysicsObject;
using sim::SettleObjects;
using sim::SettleOptions;
using sim::SettleResult;
using sim::SleepingWorldCpuSeconds;
using sim::Support;
namespace {

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

std::string FormatSeconds(double seconds) {
  std::ostringstream text;
  text << seconds << " s";
  return text.str();
}

}  // namespace

void SettleBenchmarkOptions::Check() const {
  if (object_count < 1 || object_count > 200) throw InputError("object_count: must be in 1..200");
  if (seed_count < 1) throw InputError("seed_count: must be at least 1");
  if (drop != "both" && drop != "one-after-another" && drop != "all-at-once")
    throw InputError("drop: must be one-after-another, all-at-once or both");
  if (texture_size_px < 64 || texture_size_px > 8192)
    throw InputError("texture_size_px: must be in 64..8192");
}

int RunSettleBenchmark(const SettleBenchmarkOptions& options, std::ostream& out) {
  options.Check();
  // The objects: the procedural set of seed 0, each with its collision model built once.
  std::vector<PhysicsObject> objects;
  const double setup_start = CpuSeconds();
  for (int i = 0; i < options.object_count; ++i) {
    const ObjectSpec spec = MakeObjectSpec(0, i);
    PhysicsObject object;
    object.mesh = std::make_shared<const Mesh>(MakeObjectMesh(spec, options.texture_size_px));
    object.collision = std::make_shared<const CollisionModel>(ComputeCollisionModel(*object.mesh));
    object.mass_kg = 0.15 + 0.02 * (i % 10);
    objects.push_back(object);
  }
  const double setup_s = CpuSeconds() - setup_start;
  const Support support;
  const SettleOptions settle;
  out << std::fixed << std::setprecision(4);
  out << "settle benchmark: " << options.object_count << " objects, " << options.seed_count
      << " seeds per drop mode, table, "
      << (options.random_orientation ? "random orientations" : "upright") << ", step "
      << settle.time_step_s << " s (Bullet " << BulletVersionString() << ")\n";
  out << "setup (meshes and collision models, not counted): " << setup_s << " s CPU\n";
  bool all_settled = true;
  for (const bool one_after_another : {true, false}) {
    if (options.drop != "both" && (options.drop == "one-after-another") != one_after_another)
      continue;
    DropRegion region;
    // Spread over the table, 10 cm from its edges, 0.02-0.15 m above it.
    region.xy_m = Eigen::AlignedBox2d(Eigen::Vector2d(-0.45, -0.3), Eigen::Vector2d(0.45, 0.3));
    region.random_orientation = options.random_orientation;
    region.one_after_another = one_after_another;
    const std::string mode =
        one_after_another ? "one after another every " + FormatSeconds(region.drop_interval_s)
                          : std::string("all at once");
    out << "drop " << mode << ":\n";
    std::vector<double> settle_s, baseline_s;
    int retries = 0;
    for (int k = 0; k < options.seed_count; ++k) {
      // Seeds far apart, so that one scene's retries (seed + 1, ...) never replay the next one.
      const std::uint64_t seed = options.first_seed + 1000 * static_cast<std::uint64_t>(k);
      const double start = CpuSeconds();
      const SettleResult result = SettleObjects(objects, support, region, settle, seed);
      const double cpu_s = CpuSeconds() - start;
      all_settled = all_settled && result.settled;
      retries += result.retries;
      const double sleeping_s =
          SleepingWorldCpuSeconds(objects, support, result.world_from_object, result.steps, settle);
      settle_s.push_back(cpu_s);
      baseline_s.push_back(sleeping_s);
      out << "  seed " << seed << ": " << cpu_s << " s CPU, " << result.steps << " steps ("
          << result.simulated_time_s << " s simulated), retries " << result.retries << ", settled "
          << (result.settled ? "yes" : "no") << ", max penetration "
          << result.max_penetration_m * 1000 << " mm, 1 s more moved "
          << result.confirm_max_translation_m * 1000 << " mm "
          << result.confirm_max_rotation_rad * 180 / std::numbers::pi << " deg ("
          << result.failed_confirmations << " failed before); same steps all asleep " << sleeping_s
          << " s\n";
      for (const std::string& failure : result.failed_attempts)
        out << "    retry: " << failure << "\n";
    }
    const double median = Median(settle_s), baseline = Median(baseline_s);
    out << "  settle CPU s per scene (" << mode << "): median " << median << " min "
        << *std::min_element(settle_s.begin(), settle_s.end()) << " max "
        << *std::max_element(settle_s.begin(), settle_s.end()) << ", retries " << retries
        << " (target <= 1 s median)\n";
    out << "  baseline (same steps, all bodies asleep) CPU s: median " << baseline << "\n";
    out << "  ratio settle / asleep baseline (" << mode << "): " << std::setprecision(1)
        << (baseline > 0 ? median / baseline : 0.0) << std::setprecision(4) << "\n";
  }
  return all_settled ? 0 : 1;
}

}  // namespace posebench::pipelines
