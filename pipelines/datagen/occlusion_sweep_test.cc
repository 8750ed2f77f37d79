#include "pipelines/datagen/occlusion_sweep.h"

#include <gtest/gtest.h>

#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {

namespace {

using testing::TempDir;

TEST(OcclusionSweepTest, FillsEveryVisibilityBinAndTheDatasetAgrees) {
  TempDir dir;
  // The shipped sweep's objects and orbit at 160x120, so that it runs in seconds.
  testing::WriteFile(dir / "sweep.json", R"({
    "seed": 3, "target": "obj_05_mug",
    "objects": [{"name": "obj_05_mug"}, {"name": "obj_01_box"}, {"name": "obj_06_box"},
                {"name": "obj_03_bottle"}, {"name": "obj_08_bottle"}, {"name": "obj_09_jar"}],
    "support": {"table": {}},
    "camera": {"orbit": {"elevations_deg": [20, 35, 50], "distance_m": 0.8}},
    "sensor": {"profile": "kinect_v1", "width_px": 160, "height_px": 120, "fx": 131.25, "fy": 131.25}})");
  OcclusionSweepOptions options;
  options.config_path = dir / "sweep.json";
  options.out_dir = dir / "out";
  options.per_bin = 2;
  options.quiet = true;
  std::ostringstream log;
  const OcclusionSweepSummary summary = RunOcclusionSweep(options, &log);
  EXPECT_TRUE(summary.complete) << log.str();
  for (int b = 0; b < 10; ++b)
    EXPECT_EQ(summary.frames_per_bin[b], 2) << "bin " << b << "\n" << log.str();
  EXPECT_NE(log.str().find("90-100 %"), std::string::npos);

  // The written gt_info says the same: the target is gt 0 of every frame.
  const BopReader reader(dir / "out");
  const BopScene scene = reader.ReadScene("test", 0);
  std::array<int, 10> bins{};
  for (const auto& [im_id, infos] : scene.gt_info)
    ++bins[std::min(9, static_cast<int>(infos[0].visib_fract * 10))];
  EXPECT_EQ(bins, summary.frames_per_bin);
}

TEST(OcclusionSweepTest, BadInput) {
  TempDir dir;
  OcclusionSweepOptions options;
  options.config_path = testing::SourceDir() / "scenes" / "demo.json";  // names no target
  options.out_dir = dir / "out";
  EXPECT_THROW(RunOcclusionSweep(options, nullptr), InputError);
  options.target = "obj_77_none";
  EXPECT_THROW(RunOcclusionSweep(options, nullptr), InputError);
  options.target = "obj_05_mug";
  options.per_bin = 0;
  EXPECT_THROW(RunOcclusionSweep(options, nullptr), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

}  // namespace
}  // namespace posebench::pipelines
