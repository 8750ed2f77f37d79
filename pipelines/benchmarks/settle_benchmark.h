#pragma once
// `posebench bench settle`: CPU cost of settling cluttered scenes with Bullet.

#include <cstdint>
#include <ostream>
#include <string>

namespace posebench::pipelines {

struct SettleBenchmarkOptions {
  // Objects per scene (the procedural set: boxes, cans, bottles, jars, mugs in turn).
  int object_count = 20;
  // Scenes settled per drop mode, seeds first_seed, first_seed + 1000, ...
  int seed_count = 9;
  std::uint64_t first_seed = 1;
  // Drop with uniformly random rotations instead of upright with a random yaw.
  bool random_orientation = false;
  // Which drop modes to time: "one-after-another", "all-at-once" or "both" (each in turn).
  std::string drop = "both";
  // Texture of the procedural meshes; physics ignores it, so small keeps setup fast.
  int texture_size_px = 64;
  // Throws InputError naming the field.
  void Check() const;
};

// For each drop mode, prints the CPU seconds per settle (median, min, max over seeds; collision
// models are built once beforehand and not counted; retries count), and as a baseline in the same
// run the CPU seconds of as many steps of the settled world with every body asleep (the world's
// fixed per-step cost), with a line holding the word "ratio". Returns 0 when every scene settled, 1
// otherwise.
int RunSettleBenchmark(const SettleBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
