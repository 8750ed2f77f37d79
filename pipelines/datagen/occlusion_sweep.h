#pragma once
// posebench occlusion: frames in which a target object is hidden by others by a controlled
// amount. The target stands upright at the table's center; for each candidate frame a camera is
// drawn on the scene file's orbit and one or two occluders are stood on the table between the
// camera and the target, shifted sideways by a drawn amount. The frame is rendered, the target's
// visib_fract measured as the BOP writer computes it, and the frame kept while its 10 % bin still
// needs frames. Everything draws from (seed, candidate index), so a sweep is reproducible.

#include <array>
#include <filesystem>
#include <ostream>
#include <string>

namespace posebench::pipelines {

struct OcclusionSweepOptions {
  std::filesystem::path config_path;  // a scene file; its objects are the target and occluders
  std::string target;                 // object name; "" = the scene file's "target"
  std::filesystem::path out_dir;      // BOP dataset root (test split, scene 0)
  int per_bin = 10;                   // frames wanted in each of the 10 visib_fract bins
  int max_candidates = 4000;          // give up after rendering this many candidates
  bool overwrite = false;
  bool quiet = false;
  int threads = 0;
  void Check() const;  // throws InputError("--per-bin: ...")
};

struct OcclusionSweepSummary {
  std::array<int, 10> frames_per_bin{};  // bin b holds visib_fract in [b/10, (b+1)/10)
  int candidates = 0;                    // frames rendered
  bool complete = false;                 // every bin reached per_bin
};

OcclusionSweepSummary RunOcclusionSweep(const OcclusionSweepOptions& options, std::ostream* log);

}  // namespace posebench::pipelines
