#pragma once
// `posebench bench recognize`: the Recognize call alone on the scene models of a BOP dataset (each
// built once from all its frames), against every model of a folder and, as the baseline in the
// same run, against the first `subset` of them (by obj_id). Calls alternate between the two sets,
// `repeats` rounds over the scenes; medians are printed.

#include <filesystem>
#include <ostream>
#include <string>

namespace posebench::pipelines {

struct RecognizeBenchmarkOptions {
  std::filesystem::path models_dir;  // from posebench train
  std::filesystem::path data_dir;    // a BOP dataset with camera poses
  std::string split = "test";
  int subset = 10;  // models of the baseline, >= 1
  int repeats = 5;  // rounds over the scenes, >= 1
  int threads = 0;  // 0 = one per core
  void Check() const;
};
int RunRecognizeBenchmark(const RecognizeBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
