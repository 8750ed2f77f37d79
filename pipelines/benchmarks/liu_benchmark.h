#pragma once
// `posebench bench liu`: where seed 003's recognition time goes, stage by stage, on single frames
// of a BOP dataset, beside the paper's Tab. 5 (774.5 ms a frame: sampling 12.5 ms on a GPU,
// features 47.4 ms on a TITAN Xp, hypotheses 186.2 ms and refinement 528.4 ms on an i5-3470).
// Printed: the median and mean ms per frame of each stage and the ratio of the total to 774.5 ms.
// No time is asserted.

#include <filesystem>
#include <ostream>
#include <string>

namespace posebench::pipelines {

struct LiuBenchmarkOptions {
  std::filesystem::path models_dir;  // from posebench train --method liu
  std::filesystem::path data_dir;    // a BOP dataset with depth
  std::string split = "test";
  int frames = 8;  // frames used, spread evenly over the split's images (in scene order)
  int threads = 0;
  void Check() const;
};
int RunLiuBenchmark(const LiuBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
