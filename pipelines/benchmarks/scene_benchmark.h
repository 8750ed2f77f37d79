#pragma once
// `posebench bench scene`: throughput of `posebench scene` (settle, render, write the BOP split)
// on a 10-object table scene seen from 8 cameras, against the same run on one thread.

#include <filesystem>
#include <ostream>

namespace posebench::pipelines {

struct SceneBenchmarkOptions {
  // A scene file to time; empty: the built-in one (10 default objects, 8 orbit cameras,
  // kinect_v1, 640x480).
  std::filesystem::path config_path;
  int scenes = 5;   // arrangements per run
  int threads = 0;  // of the timed run, 0 = one per core; the baseline runs on 1
  // Throws InputError naming the option.
  void Check() const;
};

// Generates the scenes twice into a temporary folder (threads, then 1 thread), prints for each
// the wall time, the setup (meshes, collision models), frames/s after the setup and per
// arrangement the settling and the rendering and writing, then the ratio of the two frames/s
// (a line holding "ratio") and whether the two datasets are byte-identical. Returns 0 when they
// are, 1 otherwise.
int RunSceneBenchmark(const SceneBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
