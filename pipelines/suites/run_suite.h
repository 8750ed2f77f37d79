#pragma once
// `posebench run SUITE.json`: the whole pipeline from one file, ending in a pass/fail gate.
//
// A suite file (format: scenes/SUITES.md) names the objects, the training turntable, the
// recognizer settings, the test scenes and/or the second-sequence comparison, and thresholds on
// the figures. RunSuite runs these stages, each into its own folder of the work folder:
//
//   train_data    RunTurntable: the training sequences (BOP, split train)
//   models        RunTrain on train_data
//   compare_data  RunTurntable again, another seed and start angle   (only with "compare")
//   compare       RunCompareModels of compare_data against models    (only with "compare")
//   test_data     GenerateScenes from the suite's scene file          (only with "test")
//   results       RunRecognize on test_data: results.csv (BOP)        (only with "test")
//   report        RunEvaluate: metrics.json, plots, report.html       (only with "test")
//
// Then every threshold is compared with its figure; all_passed is the gate.
//
// Object ids: the suite's objects[k] is obj_id k + 1 everywhere. The turntable numbers its meshes
// that way; the scene generator numbers a scene file's objects in file order, so the test stage
// writes a derived scene file (work/test_scene.json) with the scene file's objects reordered into
// the suite's order (absolute mesh paths, everything else unchanged). Every suite object must be
// in the scene file; the scene file's objects that the suite does not name are left out of the
// test scenes (they would be untrained, so every instance of them would count as a miss), and a
// note says so. Without "objects" the suite takes the scene file's objects in its order.
//
// Reuse: each stage folder holds stamp.json, the exact inputs of the stage (the options that
// change its output, the suite section it comes from, content hashes of the meshes, the
// posebench version, and the hashes of the stamps of the stages it reads). A stage is reused
// (printed "reused") when its stamp equals the one this run computes, its outputs are there, and
// no stage it reads was redone in this run; otherwise it is redone, and so is everything after it.
// Thresholds are in no stamp: changing them reruns nothing. `force` redoes every stage.
// Stages are deterministic (the same inputs give the same bytes), so a reused stage holds
// exactly what a redone one would.
//
// Test hooks (documented as such in scenes/SUITES.md): "debug_offset_m" moves every estimate
// along the camera's x axis before evaluation (a broken recognizer the gate must catch);
// "debug_oracle" replaces the recognizer's estimates by the ground truth (a perfect one).
//
// Nothing half done looks done: a stage runs into a hidden sibling folder (.NAME.partial,
// removed first if an interrupted run left one), writes its stamp last, and only then replaces
// NAME by a rename. A run killed at any moment leaves each stage either complete or absent.

#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "pipelines/evaluate/evaluate.h"
#include "pipelines/recognize/compare.h"

namespace posebench::tools {

struct RunSuiteOptions {
  std::filesystem::path suite_path;  // the suite file (JSON)                          SUITE.json
  std::filesystem::path work_dir;    // stage folders; empty = ./work/<suite file stem>  --work
  int threads = 0;                   // threads of every stage, 0 = one per core        --threads
  bool quiet = false;  // no progress bars or per-stage logs; stage lines and table stay --quiet
  bool force = false;  // redo every stage, ignoring the stamps                          --force
  // Throws InputError naming the flag when a value is impossible.
  void Check() const;
};

// One threshold of the suite against its figure.
struct GateCheck {
  std::string threshold;  // the suite's key, e.g. "min_recall_adds_0.1"
  std::string figure;     // what it bounds, e.g. "recall ADD(-S) < 0.1 d"
  double value = 0;       // the figure (NaN when it could not be computed: that fails)
  double limit = 0;       // the threshold
  bool is_minimum = true;  // pass when value >= limit (else value <= limit)
  bool passed = false;
};

struct SuiteStageResult {
  std::string name;             // train_data, models, compare_data, compare, test_data, ...
  bool reused = false;          // true when the stamp matched and nothing was redone
  double seconds = 0;           // wall time of this run's work on the stage (0 when reused)
  std::filesystem::path dir;    // the stage's folder in the work folder
};

struct RunSuiteSummary {
  std::filesystem::path work_dir;
  std::vector<SuiteStageResult> stages;  // in the order they ran
  std::vector<GateCheck> checks;         // one per threshold, in the order of SUITES.md
  bool all_passed = false;               // every check passed (the gate)
  std::optional<EvaluateSummary> evaluation;      // with a "test" section
  std::optional<CompareModelsSummary> comparison;  // with a "compare" section
  std::filesystem::path report_html;    // report/report.html, empty without a "test" section
  double seconds = 0;                   // wall time of the whole run

  // The stage of that name, or nullptr.
  const SuiteStageResult* Stage(const std::string& name) const;
};

// Reads and validates the suite file, runs (or reuses) the stages, prints one line per stage
// and, at the end, the table "figure | value | threshold | pass/FAIL" and the report path to out.
// Bad input (the suite: an unknown key, a wrong type, no or an unknown threshold, a missing
// object or scene file; or anything a stage rejects) throws InputError naming the file and key
// path before any stage runs where that can be known up front. A failed gate is not an error:
// it is all_passed == false (the CLI exits 1).
RunSuiteSummary RunSuite(const RunSuiteOptions& options, std::ostream& out);

// Validates a suite file without running anything (what RunSuite does first); throws
// InputError "<suite>: <key path>: <reason>".
void ValidateSuiteFile(const std::filesystem::path& suite_path);

}  // namespace posebench::tools
