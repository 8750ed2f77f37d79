#include "pipelines/benchmarks/scene_benchmark.h"

#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {

namespace {

using ::testing::HasSubstr;
using testing::TempDir;

TEST(SceneBenchmarkTest, TimesBothRunsAndFindsThemIdentical) {
  TempDir dir;
  testing::WriteFile(dir / "tiny.json", R"({
    "seed": 3,
    "objects": [{"name": "obj_01_box"}, {"name": "obj_02_can"}],
    "support": {"table": {"size_m": [1.0, 0.8]}},
    "camera": {"orbit": {"elevations_deg": [45], "azimuths_deg": [0, 180], "distance_m": 0.8}},
    "sensor": {"profile": "kinect_v1", "width_px": 160, "height_px": 120, "fx": 131.25, "fy": 131.25}
  })");
  SceneBenchmarkOptions options;
  options.config_path = dir / "tiny.json";
  options.scenes = 2;
  options.threads = 2;
  std::ostringstream out;
  EXPECT_EQ(RunSceneBenchmark(options, out), 0) << out.str();
  EXPECT_THAT(out.str(), HasSubstr("timed: 4 frames in"));
  EXPECT_THAT(out.str(), HasSubstr("baseline, 1 thread: 4 frames in"));
  EXPECT_THAT(out.str(), HasSubstr("ratio frames/s after setup, 2 threads / 1 thread: "));
  EXPECT_THAT(out.str(), HasSubstr("datasets byte-identical: yes"));
}

TEST(SceneBenchmarkTest, BadOptionsAreInputErrors) {
  SceneBenchmarkOptions options;
  options.scenes = 0;
  EXPECT_THROW(options.Check(), InputError);
  options = SceneBenchmarkOptions();
  options.config_path = "/nonexistent/scene.json";
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace posebench::pipelines
