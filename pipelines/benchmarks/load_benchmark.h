#pragma once
// posebench bench ...: benchmarks that print figures and ratios against a baseline measured in
// the same run (never timed assertions in tests).

#include <ostream>

namespace posebench::pipelines {

struct LoadBenchmarkOptions {
  int triangles = 1'000'000;  // size of the generated mesh
  int repetitions = 3;        // the median of this many loads is reported
  void Check() const;
};

// Writes a textured mesh of the given size as GLB, binary PLY, OBJ and binary STL into a temp
// folder, then prints for each the median LoadMesh time, the time to merely read the file's bytes
// (the baseline) and their ratio.
int RunLoadBenchmark(const LoadBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
