#pragma once
// Per-stage timing beside a BOP results file. BOP's CSV has one time per image; a recognizer
// that knows where the time went writes it here, and `posebench evaluate` reports it when the
// file is present ("timing per image and per stage where the results give it").
//
//   results.csv  ->  results_stages.json
//   {"format": "posebench stage timing 1",
//    "images": [{"scene_id": 0, "im_id": 3, "features_s": 0.051, "integration_s": 0.002,
//                "recognition_s": 0.071, "correlation_cpu_s": 0.09, "modes_cpu_s": 0.03}, ...]}
//
// features_s: keypoints, descriptors and words of the image (wall); integration_s: adding them
// to the scene model (wall); recognition_s: the recognition run after this image, 0 when none
// ran (wall); correlation_cpu_s / modes_cpu_s: that recognition's cross-correlation and mode
// finding, CPU seconds summed over the threads that ran candidates in parallel;
// verification_cpu_s (optional): the refinement and verification of its hypotheses, CPU seconds.

#include <filesystem>
#include <span>
#include <vector>

namespace posebench {

struct ImageStageTiming {
  int scene_id = 0;
  int im_id = 0;
  double features_s = 0;
  double integration_s = 0;
  double recognition_s = 0;
  double correlation_cpu_s = 0;
  double modes_cpu_s = 0;
  double verification_cpu_s = 0;  // optional in the file (0 when absent: nothing verified)
};

// results.csv -> results_stages.json (any other name gets "_stages.json" appended to its stem).
std::filesystem::path StageTimingPathFor(const std::filesystem::path& results_csv);

// Written atomically; deterministic formatting.
void WriteStageTiming(const std::filesystem::path& path, std::span<const ImageStageTiming> images);

// InputError "<path>: images[i].key: reason" for unknown keys, missing or negative figures,
// non-integer ids and an image listed twice.
std::vector<ImageStageTiming> ReadStageTiming(const std::filesystem::path& path);

// Means over the images listed; recognition figures over the images after which one ran.
struct StageTimingSummary {
  int images = 0;
  int recognitions = 0;
  double mean_features_s = 0;
  double mean_integration_s = 0;
  double mean_recognition_s = 0;
  double mean_correlation_cpu_s = 0;
  double mean_modes_cpu_s = 0;
  double mean_verification_cpu_s = 0;
};
StageTimingSummary SummarizeStageTiming(std::span<const ImageStageTiming> images);

}  // namespace posebench
