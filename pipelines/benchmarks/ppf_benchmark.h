#pragma once
// `posebench bench ppf`: our point-pair-feature recognizer beside OpenCV's (cv::ppf_match_3d,
// opencv_contrib's surface_matching) on the same single frames of a BOP dataset, the objects of
// each frame known (issue 21's protocol). Both are trained from the dataset's meshes (models/),
// both get the same scene cloud (the frame's points with PCL normals, the support plane removed),
// and for each object present each gives its best estimate. Printed per method: recall and
// precision at ADD(-S) < 0.1 d (ADD-S for objects with symmetries in models_info.json), training
// seconds per object, median seconds per frame; then the time ratio. No time is asserted.

#include <filesystem>
#include <ostream>
#include <string>

namespace posebench::pipelines {

struct PpfBenchmarkOptions {
  std::filesystem::path data_dir;  // a BOP dataset with models/ and depth
  std::string split = "test";
  int frames = 4;          // frames used, spread evenly over the split's images (in scene order)
  bool opencv = true;      // run OpenCV's detector too (about a minute per 640 x 480 frame)
  double min_visib = 0.1;  // instances less visible than this are not counted
  int threads = 0;         // ours; OpenCV's detector runs as it runs (its own parallel loops)
  void Check() const;
};
int RunPpfBenchmark(const PpfBenchmarkOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
