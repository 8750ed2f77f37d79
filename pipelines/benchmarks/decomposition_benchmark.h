#pragma once
// `posebench bench decomposition`: the convex decompositions (axis cuts and HACD) of mesh files
// side by side: wall time, hulls, hull vertices, hull volume against the solid's.

#include <ostream>
#include <string>
#include <vector>

namespace posebench::sim {

struct DecompositionBenchmarkOptions {
  std::vector<std::string> meshes;  // mesh files (any format LoadMesh reads)
  std::vector<double> scales;       // meters per mesh unit, one per mesh or none (all 1)
  double hacd_concavity_fraction = 0.02;
  // Throws InputError naming the flag.
  void Check() const;
};

// One line per mesh and method, then the totals and the ratio hacd / axis-cuts of the times.
// A mug (file name holding "mug") also reports whether points on its axis, inside the cavity,
// are outside every hull. Returns 0.
int RunDecompositionBenchmark(const DecompositionBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::sim
