#pragma once
// The render benchmark (`posebench bench render`): a cluttered table of about 200 000 triangles
// built from procedural meshes, timed as (a) a bare depth-only pass of packet rays, the ceiling
// this machine allows, (b) a full frame (depth, color, instance ids, normals, kinect_v1 noise)
// without projector-shadow rays, (c) the full frame with kinect_v1 as shipped, and (d) (c) plus
// the per-object renders of Render's defaults. Prints frames per second and the ratios of
// (b), (c), (d) to (a) on lines containing "ratio". Targets: (b) <= 1.5, (c) <= 2.5.

#include <cstdint>
#include <iosfwd>

namespace posebench::sim {

struct RenderBenchmarkOptions {
  int width_px = 640;             // image width, pixels
  int height_px = 480;            // image height, pixels
  int target_triangles = 200000;  // the scene gets objects until it has at least this many
  int frames = 40;                // timed frames per pass (passes alternate frame by frame)
  int threads = 0;                // render threads; 0 = one per core
  std::uint64_t seed = 1;         // scene layout and noise seed

  // Throws InputError naming the field when a value is impossible.
  void Check() const;
};

// Runs the benchmark and prints its figures to `out`. Returns 0 (a process exit code).
int RunRenderBenchmark(const RenderBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::sim
