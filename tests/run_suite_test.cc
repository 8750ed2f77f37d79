// posebench run (RunSuite) on a tiny suite: two default objects, one turntable elevation of a few
// frames, one cluttered arrangement seen by two cameras. Checks the gate (a recognizer whose
// poses are moved by 5 cm fails it, a perfect one passes), the reuse of stages (a rerun reuses
// all; a new test seed redoes only the stages after the test scenes; a stage whose outputs went
// missing is redone) and the suite file's errors (unknown key, no threshold, unknown threshold,
// wrong type: InputError naming the file and key path).

#include "pipelines/suites/run_suite.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench::pipelines {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using ::posebench::testing::TempDir;
using ::posebench::testing::WriteFile;

// Two objects, two cameras: small enough to run the whole pipeline in seconds (the suites train
// without the fit calibration in clutter, which pipelines/fit_calibration_test covers).
json TinyScene() {
  return json::parse(R"({
    "seed": 0,
    "objects": [{"name": "obj_01_box", "mass_kg": 0.35}, {"name": "obj_02_can", "mass_kg": 0.35}],
    "support": {"table": {"size_m": [1.0, 0.8], "texture": "wood"}},
    "drop": {"region_m": [[-0.12, -0.08], [0.12, 0.08]], "height_m": [0.05, 0.2],
             "random_orientation": false},
    "camera": {"orbit": {"elevations_deg": [45], "azimuths_deg": [0, 20],
                         "distance_m": 0.8, "target_m": [0, 0, 0.05]}},
    "sensor": {"profile": "kinect_v1"}
  })");
}

json TinySuite() {
  return json::parse(R"({
    "description": "run_suite_test: the tiny suite",
    "objects": ["obj_01_box", "obj_02_can"],
    "turntable": {"elevations_deg": [45], "frames_per_rev": 12, "distance_m": 0.8, "seed": 1},
    "recognizer": {"method": "mopg", "calibrate_scenes": 0},
    "test": {"scene_file": "scene.json", "scenes": 1, "seed": 3, "vsd": false, "overlays": 1},
    "compare": {"every": 6, "seed": 5},
    "debug_oracle": true,
    "thresholds": {"max_median_trans_err_m": 0.03, "min_recall_adds_0.1": 0.9}
  })");
}

class RunSuiteTest : public ::testing::Test {
 protected:
  void SetUp() override {
    WriteFile(dir_ / "scene.json", TinyScene().dump(2));
    options_.suite_path = dir_ / "suite.json";
    options_.work_dir = dir_ / "work";
    options_.quiet = true;
    options_.threads = 2;
  }
  void WriteSuite(const json& suite) { WriteFile(dir_ / "suite.json", suite.dump(2)); }
  // The message of the InputError RunSuite throws for `suite`, "" when it throws none.
  std::string SuiteError(const json& suite) {
    WriteSuite(suite);
    try {
      ValidateSuiteFile(options_.suite_path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  RunSuiteSummary Run(const json& suite, std::string* printed = nullptr) {
    WriteSuite(suite);
    std::ostringstream out;
    RunSuiteSummary summary = RunSuite(options_, out);
    if (printed) *printed = out.str();
    return summary;
  }
  static std::vector<std::string> Redone(const RunSuiteSummary& summary) {
    std::vector<std::string> names;
    for (const SuiteStageResult& stage : summary.stages)
      if (!stage.reused) names.push_back(stage.name);
    return names;
  }

  TempDir dir_{"posebench_run_suite_test"};
  RunSuiteOptions options_;
};

TEST_F(RunSuiteTest, BadSuitesNameTheFileAndKeyPath) {
  const std::string file = (dir_ / "suite.json").string();
  json suite = TinySuite();
  EXPECT_EQ(SuiteError(suite), "");

  suite = TinySuite();
  suite["turntable"]["frames_per_revv"] = 8;
  EXPECT_NE(SuiteError(suite).find(file + ": turntable.frames_per_revv: unknown key"),
            std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite["turntable"]["placements"] = {"upright", "standing"};
  EXPECT_NE(SuiteError(suite).find(
                file + ": turntable.placements[1]: must be upright, side, resting or sphere"),
            std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite["recognizer"]["min_vote"] = 2;
  EXPECT_NE(SuiteError(suite).find(file + ": recognizer.min_vote: unknown key"), std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite["tresholds"] = suite["thresholds"];
  EXPECT_NE(SuiteError(suite).find(file + ": tresholds: unknown key"), std::string::npos);

  suite = TinySuite();
  suite.erase("thresholds");
  EXPECT_NE(SuiteError(suite).find(file + ": missing key 'thresholds'"), std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite["thresholds"] = json::object();
  EXPECT_NE(SuiteError(suite).find(file + ": thresholds: must set at least one threshold"),
            std::string::npos);

  suite = TinySuite();
  suite["thresholds"]["min_recal_adds_0.1"] = 0.5;
  EXPECT_NE(SuiteError(suite).find(file + ": thresholds.min_recal_adds_0.1: unknown threshold"),
            std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite["thresholds"]["min_recall_adds_0.1"] = "high";
  EXPECT_NE(SuiteError(suite).find(file + ": thresholds.min_recall_adds_0.1: expected a number"),
            std::string::npos);

  suite = TinySuite();
  suite["test"]["learn"] = true;
  suite["test"]["verify"] = false;
  EXPECT_NE(SuiteError(suite).find(file + ": test.learn: learns from verified detections only"),
            std::string::npos)
      << SuiteError(suite);
  suite["test"]["verify"] = true;
  suite["recognizer"]["method"] = "ppf";
  suite.erase("compare");
  EXPECT_NE(SuiteError(suite).find(file + ": test.learn: only posebench's MoG methods"),
            std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite["test"]["scenes"] = "one";
  EXPECT_NE(SuiteError(suite).find(file + ": test.scenes: expected a number"), std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite["objects"][1] = "obj_99_nothing";
  EXPECT_NE(SuiteError(suite).find(file + ": objects[1]: no default object 'obj_99_nothing'"),
            std::string::npos);

  // A suite object that the test scenes do not contain could never be found in them.
  suite = TinySuite();
  suite["objects"].push_back("obj_03_bottle");
  EXPECT_NE(SuiteError(suite).find(file + ": objects[2]: not in the test scene file"),
            std::string::npos)
      << SuiteError(suite);

  suite = TinySuite();
  suite.erase("compare");
  suite["thresholds"]["min_compare_recognition_rate"] = 0.5;
  EXPECT_NE(SuiteError(suite).find("thresholds.min_compare_recognition_rate: needs a \"compare\""),
            std::string::npos);

  // Lengths beyond kMaxPlausibleDistanceM: a turntable camera 1e19 m away aborted in Embree.
  suite = TinySuite();
  suite["turntable"]["distance_m"] = 1e19;
  EXPECT_NE(SuiteError(suite).find(file + ": turntable.distance_m: must be at most 100000 m"),
            std::string::npos)
      << SuiteError(suite);
  suite = TinySuite();
  suite["compare"]["max_translation_m"] = 1e300;
  EXPECT_NE(SuiteError(suite).find(file + ": compare.max_translation_m: must be at most"),
            std::string::npos)
      << SuiteError(suite);
  suite = TinySuite();
  suite["debug_offset_m"] = -1e19;
  EXPECT_NE(SuiteError(suite).find(file + ": debug_offset_m: must be within +-100000 m"),
            std::string::npos)
      << SuiteError(suite);

  // RunSuite itself rejects it before any stage runs.
  suite = TinySuite();
  suite["test"]["seeed"] = 3;
  WriteSuite(suite);
  std::ostringstream out;
  EXPECT_THROW(RunSuite(options_, out), InputError);
  EXPECT_FALSE(fs::exists(dir_ / "work" / "train_data"));
}

// An external recognizer as a suite's method (recognizer.command, run in the suite's folder): the
// suite trains nothing, runs the program on its test scenes and gates its results like any
// other. The program is the test script that returns the ground truth moved by 2 mm.
TEST_F(RunSuiteTest, ExternalCommandIsASuiteMethod) {
  fs::copy_file(testing::SourceDir() / "tests" / "external" / "gt_recognizer.py",
                dir_ / "gt_recognizer.py");
  json suite = TinySuite();
  suite.erase("compare");
  suite.erase("debug_oracle");
  suite["recognizer"] = {{"command", "python3 gt_recognizer.py {data} {split} {out}"}};
  std::string printed;
  const RunSuiteSummary summary = Run(suite, &printed);
  EXPECT_EQ(Redone(summary), (std::vector<std::string>{"test_data", "results", "report"}));
  ASSERT_TRUE(summary.runs.at(0).evaluation.has_value());
  EXPECT_TRUE(summary.all_passed) << printed;
  EXPECT_DOUBLE_EQ(summary.runs.at(0).evaluation->recall_01, 1.0);
  EXPECT_FALSE(fs::exists(dir_ / "work" / "models"));

  // A command that fails stops the suite with its one line; a suite mixing a command with
  // posebench's training settings or compare-models is refused when read.
  suite["recognizer"]["command"] = "python3 gt_recognizer.py {data} {split} {out} fail";
  options_.force = true;
  try {
    Run(suite);
    FAIL() << "a failing command passed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("failed (exit status 3)"), std::string::npos) << e.what();
  }
  json mixed = suite;
  mixed["recognizer"]["method"] = "ppf";
  EXPECT_NE(SuiteError(mixed).find("recognizer.method: is a setting of posebench's own methods"),
            std::string::npos)
      << SuiteError(mixed);
  json with_compare = TinySuite();
  with_compare["recognizer"] = {{"command", "true"}};
  EXPECT_NE(SuiteError(with_compare).find("compare-models runs posebench's MoG methods"),
            std::string::npos)
      << SuiteError(with_compare);
}

// Several recognizers side by side: each trained (mopg twice with the same training: one
// folder), run and gated with its own thresholds on the same frames, and one page of them all.
// The ground-truth script finds every instance, so the union does too; ppf's impossible threshold
// fails the gate for ppf alone.
TEST_F(RunSuiteTest, RecognizersSideBySide) {
  fs::copy_file(testing::SourceDir() / "tests" / "external" / "gt_recognizer.py",
                dir_ / "gt_recognizer.py");
  json suite = TinySuite();
  suite.erase("compare");
  suite.erase("debug_oracle");
  suite.erase("recognizer");
  suite["thresholds"] = {{"min_precision_adds_0.1", 0.0}};
  suite["recognizers"] = json::parse(R"([
    {"method": "mopg", "calibrate_scenes": 0},
    {"name": "mopg_single", "method": "mopg", "calibrate_scenes": 0, "single_frame": true},
    {"method": "ppf", "calibrate_scenes": 0, "thresholds": {"min_recall_adds_0.1": 1.01}},
    {"name": "gt", "command": "python3 gt_recognizer.py {data} {split} {out}",
     "thresholds": {"min_recall_adds_0.1": 0.99}}
  ])");
  std::string printed;
  const RunSuiteSummary summary = Run(suite, &printed);
  EXPECT_EQ(Redone(summary),
            (std::vector<std::string>{"train_data", "models_mopg", "models_ppf", "test_data",
                                      "results_mopg", "report_mopg", "results_mopg_single",
                                      "report_mopg_single", "results_ppf", "report_ppf",
                                      "results_gt", "report_gt", "peers"}))
      << printed;
  EXPECT_FALSE(fs::exists(dir_ / "work" / "models_mopg_single"));
  ASSERT_EQ(summary.runs.size(), 4u);
  EXPECT_EQ(summary.runs[3].name, "gt");
  EXPECT_DOUBLE_EQ(summary.runs[3].evaluation->recall_01, 1.0);
  EXPECT_FALSE(summary.all_passed);  // ppf's 1.01
  ASSERT_EQ(summary.checks.size(), 4u);
  for (const GateCheck& check : summary.checks)
    EXPECT_EQ(check.passed, check.recognizer != "ppf") << check.recognizer;
  EXPECT_NE(printed.find("FAILED: 3 of 4 thresholds met (mopg 1 of 1, mopg_single 1 of 1, ppf 0 "
                         "of 1, gt 1 of 1)"),
            std::string::npos)
      << printed;
  EXPECT_EQ(summary.report_html, dir_ / "work" / "peers" / "report.html");
  const json peers = json::parse(testing::ReadFile(dir_ / "work" / "peers" / "peers.json"));
  ASSERT_EQ(peers["recognizers"].size(), 4u);
  EXPECT_EQ(peers["recognizers"][2]["gate"], "FAIL (0 of 1)");
  EXPECT_EQ(peers["union"]["found"], peers["valid_gt_instances"]);
  EXPECT_GT(peers["valid_gt_instances"].get<int>(), 0);
  for (const json& object : peers["per_object"]) {
    EXPECT_EQ(object["found"]["gt"], object["valid_gt_instances"]);
    EXPECT_EQ(object["found_by_none"], 0);
  }
  const std::string html = testing::ReadFile(summary.report_html);
  EXPECT_NE(html.find("href=\"../report_ppf/report.html\""), std::string::npos);
  EXPECT_NE(html.find("obj_01_box (1)"), std::string::npos);

  // A rerun reuses every stage; a new threshold redoes only the page (it shows the verdicts).
  EXPECT_TRUE(Redone(Run(suite)).empty());
  suite["recognizers"][2]["thresholds"] = {{"min_recall_adds_0.1", 0.0}};
  const RunSuiteSummary passed = Run(suite, &printed);
  EXPECT_EQ(Redone(passed), (std::vector<std::string>{"peers"}));
  EXPECT_TRUE(passed.all_passed) << printed;
}

TEST_F(RunSuiteTest, BadRecognizerListsNameTheEntry) {
  const std::string file = (dir_ / "suite.json").string();
  json suite = TinySuite();
  suite.erase("recognizer");
  suite["recognizers"] = json::parse(R"([{"method": "mopg"}, {"method": "mopg"}])");
  EXPECT_NE(SuiteError(suite).find(file + ": recognizers[1]: the name 'mopg' is used twice"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] = json::parse(R"([{"method": "mopg"}, {"command": "true"}])");
  EXPECT_NE(SuiteError(suite).find(file + ": recognizers[1]: missing key 'name'"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] = json::parse(R"([{"name": "My Method", "method": "mopg"}])");
  EXPECT_NE(SuiteError(suite).find(file + ": recognizers[0].name: a name must be 1-40 of a-z"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] = json::parse(
      R"([{"method": "mopg"}, {"method": "ppf", "thresholds": {"min_compare_recognition_rate": 1}}])");
  EXPECT_NE(SuiteError(suite).find(
                file + ": recognizers[1].thresholds.min_compare_recognition_rate: compare-models "
                       "runs the MoG methods"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] = json::parse(R"([{"method": "mopg"}, {"method": "ppf", "learn": true}])");
  EXPECT_NE(SuiteError(suite).find(file + ": recognizers[1].learn: only posebench's MoG methods"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] = json::parse(R"([{"method": "ppf"}])");
  EXPECT_NE(SuiteError(suite).find(file + ": compare: compare-models runs the MoG methods"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizer"] = {{"method", "mopg"}};
  EXPECT_NE(SuiteError(suite).find(file + ": recognizers: either one \"recognizer\""),
            std::string::npos)
      << SuiteError(suite);
  suite.erase("recognizer");
  suite["recognizers"] = json::parse(R"([{"method": "mopg", "tang_geometry": "exact"}])");
  EXPECT_NE(SuiteError(suite).find(
                file + ": recognizers[0].tang_geometry: is a setting of tang, not mopg"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] =
      json::parse(R"([{"method": "mopg"}, {"method": "tang", "tang_geometry": "guessed"}])");
  EXPECT_NE(SuiteError(suite).find(file + ": recognizers[1].tang_geometry: must be reconstructed "
                                          "or exact, got 'guessed'"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] =
      json::parse(R"([{"method": "mopg"}, {"method": "tang", "tang_geometry": "exact"}])");
  EXPECT_EQ(SuiteError(suite), "");
  suite["recognizers"] = json::parse(R"([{"method": "ppf", "liu_radius_fraction": 0.5}])");
  EXPECT_NE(SuiteError(suite).find(
                file + ": recognizers[0].liu_radius_fraction: is a setting of liu, not ppf"),
            std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] = json::parse(R"([{"method": "liu", "liu_radius_fraction": 0}])");
  EXPECT_NE(
      SuiteError(suite).find(file + ": recognizers[0].liu_radius_fraction: must be in (0, 4]"),
      std::string::npos)
      << SuiteError(suite);
  suite["recognizers"] =
      json::parse(R"([{"method": "mopg"}, {"method": "liu", "liu_radius_fraction": 0.1667}])");
  EXPECT_EQ(SuiteError(suite), "");
  // A mopg and a ppf with compare-models: compare runs for mopg only (its thresholds too).
  suite["recognizers"] = json::parse(R"([{"method": "mopg"}, {"method": "ppf"}])");
  EXPECT_EQ(SuiteError(suite), "");
}

// The gate is checked with the "debug_oracle" recognizer (estimates = ground truth), so that it
// fails only because of the 5 cm offset and not because of the real recognizer's current
// accuracy on clutter (the regression suite gates that); training, compare-models and the
// scenes still run for real.
// One test for the whole sequence of runs, since each step builds on the work folder of the one
// before (running the pipeline again for each would be several times slower).
TEST_F(RunSuiteTest, GateAndReuse) {
  const std::vector<std::string> all = {"train_data", "models",  "compare_data", "compare",
                                        "test_data",  "results", "report"};
  std::string printed;
  const RunSuiteSummary first = Run(TinySuite(), &printed);
  EXPECT_EQ(Redone(first), all);
  ASSERT_TRUE(first.runs.at(0).evaluation.has_value());
  ASSERT_EQ(first.checks.size(), 2u);
  ASSERT_TRUE(first.runs.at(0).comparison.has_value());
  EXPECT_GT(first.runs.at(0).comparison->trials, 0);
  EXPECT_TRUE(first.all_passed) << printed;
  EXPECT_LT(first.runs.at(0).evaluation->median_trans_err_m, 0.03) << printed;
  EXPECT_TRUE(fs::is_regular_file(first.report_html));
  EXPECT_TRUE(fs::is_regular_file(dir_ / "work" / "test_scene.json"));
  EXPECT_NE(printed.find("PASSED"), std::string::npos);
  EXPECT_NE(printed.find("report: " + first.report_html.string()), std::string::npos);
  // The verdict page: the gate's thresholds with their results, compare-models, a link to the
  // report.
  EXPECT_EQ(first.verdict_html, dir_ / "work" / "verdict.html");
  EXPECT_NE(printed.find("verdict: " + first.verdict_html.string()), std::string::npos);
  const std::string verdict = ::posebench::testing::ReadFile(first.verdict_html);
  EXPECT_NE(verdict.find("PASS</span>, 2 of 2 thresholds met"), std::string::npos) << verdict;
  EXPECT_NE(verdict.find("<code>min_recall_adds_0.1</code>"), std::string::npos) << verdict;
  EXPECT_NE(verdict.find("compare-models"), std::string::npos) << verdict;
  EXPECT_NE(verdict.find("href=\"report/report.html\""), std::string::npos) << verdict;
  for (const std::string& name : all) {
    EXPECT_TRUE(fs::is_regular_file(dir_ / "work" / name / "stamp.json")) << name;
    EXPECT_FALSE(fs::exists(dir_ / "work" / ("." + name + ".partial"))) << name;
  }

  // The same suite again: every stage reused, the same figures.
  const RunSuiteSummary again = Run(TinySuite(), &printed);
  EXPECT_TRUE(Redone(again).empty());
  for (const std::string& name : all)
    EXPECT_TRUE(std::regex_search(printed, std::regex("\\[" + name + "\\] reused"))) << name;
  EXPECT_EQ(again.runs.at(0).evaluation->median_trans_err_m,
            first.runs.at(0).evaluation->median_trans_err_m);
  EXPECT_TRUE(again.all_passed);

  // A broken recognizer (every pose 5 cm off): only the report is redone, and the gate fails.
  json broken = TinySuite();
  broken["debug_offset_m"] = 0.05;
  const RunSuiteSummary failed = Run(broken, &printed);
  EXPECT_EQ(Redone(failed), std::vector<std::string>{"report"});
  EXPECT_FALSE(failed.all_passed) << printed;
  EXPECT_GT(failed.runs.at(0).evaluation->median_trans_err_m, 0.03);
  EXPECT_LT(failed.runs.at(0).evaluation->recall_01, 0.9);
  EXPECT_NE(printed.find("FAIL"), std::string::npos);
  EXPECT_NE(printed.find("FAILED"), std::string::npos);
  EXPECT_EQ(failed.ThresholdsMet(), 0);
  EXPECT_EQ(failed.GateFailure(), "suite gate failed: 0 of 2 thresholds met");
  // Its verdict says so, and names the objects missed with their cause (the poses 5 cm off
  // are estimates of the right objects: wrong poses).
  const std::string failed_verdict = ::posebench::testing::ReadFile(failed.verdict_html);
  EXPECT_NE(failed_verdict.find("FAIL</span>, 0 of 2 thresholds met"), std::string::npos);
  EXPECT_NE(failed_verdict.find("below the recall threshold"), std::string::npos) << failed_verdict;
  EXPECT_NE(failed_verdict.find("wrong pose (estimated, not matched)"), std::string::npos)
      << failed_verdict;

  // Thresholds are in no stamp: loosening them reruns nothing, and the gate passes.
  broken["thresholds"]["max_median_trans_err_m"] = 0.2;
  broken["thresholds"]["min_recall_adds_0.1"] = 0;
  const RunSuiteSummary loosened = Run(broken);
  EXPECT_TRUE(Redone(loosened).empty());
  EXPECT_TRUE(loosened.all_passed);

  // Back to the real recognizer with another seed of the test scenes: training is reused.
  json reseeded = TinySuite();
  reseeded["test"]["seed"] = 4;
  const RunSuiteSummary third = Run(reseeded, &printed);
  EXPECT_EQ(Redone(third), (std::vector<std::string>{"test_data", "results", "report"}));
  EXPECT_TRUE(third.all_passed) << printed;

  // Learning (recognize --learn) is a setting of the results stage: the real recognizer learns
  // and only the results and the report are redone.
  json learning = reseeded;
  learning.erase("debug_oracle");
  learning["test"]["learn"] = true;
  const RunSuiteSummary learned = Run(learning, &printed);
  EXPECT_EQ(Redone(learned), (std::vector<std::string>{"results", "report"})) << printed;
  EXPECT_EQ(json::parse(::posebench::testing::ReadFile(dir_ / "work" / "results" /
                                                       "stamp.json"))["inputs"]["learn"],
            true);
  learning["test"]["learn"] = false;
  EXPECT_EQ(Redone(Run(learning)), (std::vector<std::string>{"results", "report"}));

  // A stage whose outputs went missing is redone, and so is what reads it (results of the
  // redone models), while the stages before it are reused.
  fs::remove(dir_ / "work" / "models" / "models.json");
  const RunSuiteSummary repaired = Run(reseeded);
  EXPECT_EQ(Redone(repaired), (std::vector<std::string>{"models", "compare", "results", "report"}));

  // --force redoes everything.
  options_.force = true;
  const RunSuiteSummary forced = Run(reseeded);
  EXPECT_EQ(Redone(forced), all);
  EXPECT_EQ(forced.runs.at(0).evaluation->median_trans_err_m,
            third.runs.at(0).evaluation->median_trans_err_m);

  // Through the CLI, a failed gate exits 1 with one line on stderr saying why (it was silent).
  // Last: the executable's build fingerprint differs from this test's, so it redoes the stages.
  json strict = reseeded;
  strict["thresholds"]["min_recall_adds_0.1"] = 1.5;  // no recall reaches it
  WriteSuite(strict);
  const ::posebench::testing::CommandResult cli = ::posebench::testing::RunPosebench(
      "run " + ::posebench::testing::ShellQuoted(options_.suite_path) + " --work " +
      ::posebench::testing::ShellQuoted(options_.work_dir) + " --quiet --threads 2");
  EXPECT_EQ(cli.exit_code, 1) << cli.err;
  EXPECT_EQ(cli.err, "posebench: error: suite gate failed: 1 of 2 thresholds met\n");
  EXPECT_NE(cli.out.find("FAILED: 1 of 2 thresholds met"), std::string::npos) << cli.out;
}

}  // namespace
}  // namespace posebench::pipelines
