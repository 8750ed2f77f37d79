#pragma once
// The render benchmark (`posebench bench render`): a cluttered table of about 200 000 triangles
// built from procedural meshes, timed as (a) a bare depth-only pass of packet rays, the ceiling
// this machine allows; (b) the full frame's exact images with the ideal sensor (depth, color,
// instance ids, normals; what the noise model adds is (c) - (b)); (c) a full frame with the
// kinect_v1 noise but without projector-shadow rays; (d) the full frame with kinect_v1 as
// shipped; (e) (d) tracing a projector ray for every facing hit, as before the proof from the
// depth; (f) (d) plus the per-object renders of Render's defaults. Prints frames per second and
// the ratios of (b) to (f) to (a) on lines containing "ratio". Targets: (c) <= 1.5,
// (d) <= 2.5.

#include <cstdint>
#include <iosfwd>

namespace posebench::pipelines {

struct RenderBenchmarkOptions {
  int width_px = 640;             // image width, pixels
  int height_px = 480;            // image height, pixels
  int target_triangles = 200000;  // the scene gets objects until it has at least this many
  int frames = 40;                // timed frames per pass (passes alternate in 4 rounds)
  int threads = 0;                // render threads; 0 = one per core
  std::uint64_t seed = 1;         // scene layout and noise seed

  // Throws InputError naming the field when a value is impossible.
  void Check() const;
};

// Runs the benchmark and prints its figures to `out`. Returns 0 (a process exit code).
int RunRenderBenchmark(const RenderBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
