// The fit threshold calibrated in clutter (issue 20): the choice on a precision-recall curve, and
// a whole calibration on a small turntable: its record in models.json, what recognize then uses,
// and no record with --calibrate-scenes 0.

#include "pipelines/recognize/fit_calibration.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "pipelines/datagen/turntable.h"
#include "pipelines/recognize/train.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {
namespace {

namespace fs = std::filesystem;
using internal::ChooseFitThreshold;
using internal::PrecisionLowerBound;
using internal::ScoredPoint;

TEST(FitCalibration, PrecisionLowerBoundShrinksWithFewEstimates) {
  EXPECT_NEAR(PrecisionLowerBound(1.0, 9), 0.9, 1e-12);  // n / (n + 1) for a clean record
  EXPECT_LT(PrecisionLowerBound(0.9, 200), 0.9);         // right at the target: not enough
  EXPECT_GT(PrecisionLowerBound(0.95, 400), 0.93);
  EXPECT_EQ(PrecisionLowerBound(1.0, 0), 0);
}

TEST(FitCalibration, KeepsTheMostInstancesAtTheTargetPrecision) {
  // 100 estimates, scores falling by 0.005 from 0.995: the first 50 true, then one false in
  // every 10 (precision 0.95 at the last); 100 instances in all, so recall = true / 100.
  std::vector<ScoredPoint> points;
  int tp = 0;
  for (int i = 0; i < 100; ++i) {
    if (i < 50 || i % 10 != 9) ++tp;
    points.push_back({0.995 - 0.005 * i, double(tp) / (i + 1), tp / 100.0});
  }
  // At 0.9 the last true detection (the 99th estimate, score 0.505; the false 100th is left
  // out), the threshold halfway down to the next score.
  auto chosen = ChooseFitThreshold(points, 0.9, 0.25);
  EXPECT_DOUBLE_EQ(chosen.recall, 0.95);
  EXPECT_NEAR(chosen.min_fit, 0.5025, 1e-9);
  // At 0.94 the last points' precision (0.96 on 99) is not sure enough: an earlier one.
  chosen = ChooseFitThreshold(points, 0.94, 0.25);
  EXPECT_LT(chosen.recall, 0.95);
  EXPECT_GE(PrecisionLowerBound(chosen.precision,
                                int(std::lround(chosen.recall * 100 / chosen.precision))),
            0.94);
  EXPECT_GT(chosen.min_fit, 0.51);
  // Nothing reaches it: no threshold.
  EXPECT_LT(ChooseFitThreshold(points, 1.01, 0.25).min_fit, 0);
  // A single estimate is never sure enough for 0.9.
  EXPECT_LT(ChooseFitThreshold({{0.3, 1.0, 1.0}}, 0.9, 0.25).min_fit, 0);
}

TEST(FitCalibration, TrainRecordsItAndRecognizeUsesIt) {
  testing::TempDir dir("posebench_fit_calibration");
  TurntableOptions turntable;
  turntable.mesh_paths = {testing::SourceDir() / "meshes" / "obj_01_box.glb",
                          testing::SourceDir() / "meshes" / "obj_02_can.glb"};
  turntable.out_dir = dir.path() / "turntable";
  turntable.elevations_deg = {35};
  turntable.frames_per_rev = 12;
  turntable.quiet = true;
  RunTurntable(turntable, nullptr);

  TrainOptions train;
  train.data_dir = turntable.out_dir;
  train.out_dir = dir.path() / "models";
  train.fit_calibration.scenes = 1;
  train.quiet = true;
  RunTrain(train, nullptr);
  const nlohmann::json manifest =
      nlohmann::json::parse(ReadFileContents(train.out_dir / "models.json"));
  ASSERT_TRUE(manifest.contains("fit_calibration")) << manifest.dump(2);
  const nlohmann::json& record = manifest["fit_calibration"];
  EXPECT_EQ(record["scenes"], 1);
  EXPECT_EQ(record["objects"], 8);  // make-scene's count: at least 8 instances
  for (const bool single_frame : {false, true}) {
    const nlohmann::json& entry = record[single_frame ? "single_frame" : "fused"];
    ASSERT_TRUE(entry.contains("min_fit")) << entry.dump();
    const auto calibrated = CalibratedMinFit(train.out_dir, single_frame);
    if (entry["min_fit"].is_number()) {
      ASSERT_TRUE(calibrated.has_value());
      EXPECT_DOUBLE_EQ(*calibrated, entry["min_fit"].get<double>());
      EXPECT_GE(*calibrated, 0.25);
      EXPECT_LE(*calibrated, 0.95);
      EXPECT_GE(entry["precision"].get<double>(), 0.9);
    } else {
      EXPECT_FALSE(calibrated.has_value());
    }
  }
  // No scratch folder left in the models folder or beside it.
  EXPECT_FALSE(fs::exists(train.out_dir / ".fit-calibration"));
  for (const auto& entry : fs::directory_iterator(dir.path()))
    EXPECT_EQ(entry.path().filename().string().find("calibration"), std::string::npos);

  train.out_dir = dir.path() / "models_uncalibrated";
  train.fit_calibration.scenes = 0;
  RunTrain(train, nullptr);
  EXPECT_FALSE(CalibratedMinFit(train.out_dir, false).has_value());
  EXPECT_FALSE(nlohmann::json::parse(ReadFileContents(train.out_dir / "models.json"))
                   .contains("fit_calibration"));

  // A record out of range is bad input, named.
  nlohmann::json bad = manifest;
  bad["fit_calibration"]["fused"]["min_fit"] = 7;
  WriteFileAtomically(dir.path() / "models" / "models.json", bad.dump());
  EXPECT_THROW(CalibratedMinFit(dir.path() / "models", false), InputError);
}

}  // namespace
}  // namespace posebench::pipelines
