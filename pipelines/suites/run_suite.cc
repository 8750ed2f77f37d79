#include "pipelines/suites/run_suite.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <sstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/bop/results_csv.h"
#include "core/error.h"
#include "core/util.h"
#include "eval/peers.h"
#include "pipelines/datagen/occlusion_sweep.h"
#include "pipelines/datagen/scene_generator.h"
#include "pipelines/datagen/turntable.h"
#include "pipelines/recognize/dataset_frames.h"
#include "pipelines/recognize/recognize.h"
#include "pipelines/recognize/train.h"
#include "pipelines/suites/suite_file.h"
#include "pipelines/suites/verdict_page.h"
#include "pipelines/version.h"
#include "recognizer/model_files/binary_io.h"

namespace posebench::pipelines {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using internal::CompareSection;
using internal::FindThreshold;
using internal::FormatValue;
using internal::kThresholds;
using internal::Limit;
using internal::RecognizerSection;
using internal::Suite;
using internal::TestSection;
using internal::Threshold;
using internal::ThresholdSpec;
using internal::VerdictHtml;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kStampFile = "stamp.json";

double Figure(const std::string& key, const std::optional<EvaluateSummary>& e,
              const std::optional<CompareModelsSummary>& c) {
  if (key == "min_compare_recognition_rate") return c ? c->recognition_rate : kNaN;
  if (key == "max_compare_median_rot_err_deg") return c ? c->median_rotation_error_deg : kNaN;
  if (key == "max_compare_median_trans_err_m") return c ? c->median_translation_error_m : kNaN;
  if (!e) return kNaN;
  if (key == "min_ar_bop19") return e->ar_bop19;
  if (key == "min_ar_vsd") return e->ar_vsd;
  if (key == "min_ar_mssd") return e->ar_mssd;
  if (key == "min_ar_mspd") return e->ar_mspd;
  if (key == "min_precision_adds_0.1") return e->precision_01;
  if (key == "min_recall_adds_0.1") return e->recall_01;
  if (key == "min_f1_adds_0.1") return e->f1_01;
  if (key == "min_precision_adds_0.15") return e->precision_015;
  if (key == "min_recall_adds_0.15") return e->recall_015;
  if (key == "min_f1_adds_0.15") return e->f1_015;
  if (key == "min_recognition_rate") return e->recognition_rate;
  if (key == "max_median_rot_err_deg") return e->median_rot_err_deg;
  if (key == "max_median_trans_err_m") return e->median_trans_err_m;
  if (key == "min_share_under_5cm_10deg") return e->share_under_5cm_10deg;
  return kNaN;
}

// A content fingerprint for stamps (not a security hash; a stamp only has to notice that an
// input changed).
std::string HashText(std::string_view bytes) {
  char text[32];
  std::snprintf(text, sizeof(text), "fnv1a64:%016llx",
                static_cast<unsigned long long>(recognizer::Fnv1a64(bytes)));
  return text;
}

// The running executable's fingerprint: a rebuilt posebench (a changed recognizer) must not
// reuse the stages of the old one, even when the version string is the same.
const std::string& BuildFingerprint() {
  static const std::string fingerprint = [] {
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    if (ec) return std::string("unknown");
    try {
      return HashText(ReadFileContents(self));
    } catch (const InputError&) {
      return std::string("unknown");
    }
  }();
  return fingerprint;
}

// ---------------------------------------------------------------------------------------------
// Stages.

struct StageState {
  std::string name;
  fs::path dir;
  std::string stamp_hash;
  bool ran = false;  // redone in this run
};

class StageRunner {
 public:
  StageRunner(fs::path work_dir, bool force, std::ostream& out, RunSuiteSummary& summary)
      : work_dir_(std::move(work_dir)), force_(force), out_(out), summary_(summary) {}

  // Runs `body(tmp_dir)` unless the stage can be reused; `outputs` are paths relative to the
  // stage folder that must exist for reuse.
  StageState Run(const std::string& name, json inputs, const std::vector<const StageState*>& deps,
                 const std::vector<std::string>& outputs,
                 const std::function<void(const fs::path&)>& body) {
    StageState state;
    state.name = name;
    state.dir = work_dir_ / name;
    json stamp = {{"stage", name},
                  {"posebench", Version()},
                  {"build", BuildFingerprint()},
                  {"inputs", std::move(inputs)}};
    bool deps_ran = false;
    for (const StageState* dep : deps) {
      stamp["depends_on"][dep->name] = dep->stamp_hash;
      deps_ran = deps_ran || dep->ran;
    }
    const std::string stamp_text = stamp.dump(2) + "\n";
    state.stamp_hash = HashText(stamp_text);

    std::error_code ec;
    bool reusable = !force_ && !deps_ran && fs::is_regular_file(state.dir / kStampFile, ec);
    if (reusable) reusable = ReadFileContents(state.dir / kStampFile) == stamp_text;
    for (const std::string& output : outputs)
      reusable = reusable && fs::exists(state.dir / output, ec);
    SuiteStageResult result{name, reusable, 0, state.dir};
    if (reusable) {
      out_ << "[" << name << "] reused " << state.dir.string() << "\n";
      summary_.stages.push_back(result);
      return state;
    }
    out_ << "[" << name << "] running\n" << std::flush;
    const auto start = std::chrono::steady_clock::now();
    const fs::path tmp = work_dir_ / ("." + name + ".partial");
    fs::remove_all(tmp, ec);
    fs::create_directories(tmp, ec);
    if (ec) throw InputError(tmp, "cannot create the stage folder: " + ec.message());
    body(tmp);
    WriteFileAtomically(tmp / kStampFile, stamp_text);  // last: the stage is now complete
    // The old folder steps aside before the new one moves in, so that at no time is there a
    // half-removed stage folder; an interruption leaves either folder whole (or none: rerun).
    const fs::path old = work_dir_ / ("." + name + ".old");
    fs::remove_all(old, ec);
    if (fs::exists(state.dir, ec)) fs::rename(state.dir, old, ec);
    if (ec) throw InputError(state.dir, "cannot move the previous stage aside: " + ec.message());
    fs::rename(tmp, state.dir, ec);
    if (ec)
      throw InputError(state.dir, "cannot move the finished stage into place: " + ec.message());
    fs::remove_all(old, ec);
    result.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    char line[64];
    std::snprintf(line, sizeof(line), "%.1f s", result.seconds);
    out_ << "[" << name << "] done in " << line << "\n";
    state.ran = true;
    summary_.stages.push_back(result);
    return state;
  }

  static std::string Version() {
    const std::string text = VersionText();
    return text.substr(0, text.find('\n'));
  }

 private:
  fs::path work_dir_;
  bool force_;
  std::ostream& out_;
  RunSuiteSummary& summary_;
};

json MeshFingerprints(const Suite& suite) {
  json meshes = json::array();
  for (const fs::path& mesh : suite.mesh_paths)
    meshes.push_back({{"path", mesh.string()}, {"content", HashText(ReadFileContents(mesh))}});
  return meshes;
}

json Nullable(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }
double FromNullable(const json& value) { return value.is_number() ? value.get<double>() : kNaN; }

// The figures the gate needs are saved beside each stage's outputs, so a reused stage still
// gives them without rerunning (or re-parsing another command's report format).
json EvaluateToJson(const EvaluateSummary& s) {
  return {{"ar_bop19", Nullable(s.ar_bop19)},
          {"ar_vsd", Nullable(s.ar_vsd)},
          {"ar_mssd", Nullable(s.ar_mssd)},
          {"ar_mspd", Nullable(s.ar_mspd)},
          {"precision_01", Nullable(s.precision_01)},
          {"recall_01", Nullable(s.recall_01)},
          {"f1_01", Nullable(s.f1_01)},
          {"precision_015", Nullable(s.precision_015)},
          {"recall_015", Nullable(s.recall_015)},
          {"f1_015", Nullable(s.f1_015)},
          {"recognition_rate", Nullable(s.recognition_rate)},
          {"median_rot_err_deg", Nullable(s.median_rot_err_deg)},
          {"median_trans_err_m", Nullable(s.median_trans_err_m)},
          {"share_under_5cm_10deg", Nullable(s.share_under_5cm_10deg)},
          {"mean_time_per_image_s", Nullable(s.mean_time_per_image_s)},
          {"estimates", s.estimates},
          {"gt_instances", s.gt_instances},
          {"valid_gt_instances", s.valid_gt_instances}};
}
EvaluateSummary EvaluateFromJson(const json& j) {
  EvaluateSummary s;
  s.ar_bop19 = FromNullable(j.at("ar_bop19"));
  s.ar_vsd = FromNullable(j.at("ar_vsd"));
  s.ar_mssd = FromNullable(j.at("ar_mssd"));
  s.ar_mspd = FromNullable(j.at("ar_mspd"));
  s.precision_01 = FromNullable(j.at("precision_01"));
  s.recall_01 = FromNullable(j.at("recall_01"));
  s.f1_01 = FromNullable(j.at("f1_01"));
  s.precision_015 = FromNullable(j.at("precision_015"));
  s.recall_015 = FromNullable(j.at("recall_015"));
  s.f1_015 = FromNullable(j.at("f1_015"));
  s.recognition_rate = FromNullable(j.at("recognition_rate"));
  s.median_rot_err_deg = FromNullable(j.at("median_rot_err_deg"));
  s.median_trans_err_m = FromNullable(j.at("median_trans_err_m"));
  s.share_under_5cm_10deg = FromNullable(j.at("share_under_5cm_10deg"));
  s.mean_time_per_image_s = FromNullable(j.at("mean_time_per_image_s"));
  s.estimates = j.at("estimates").get<int>();
  s.gt_instances = j.at("gt_instances").get<int>();
  s.valid_gt_instances = j.at("valid_gt_instances").get<int>();
  return s;
}
json CompareToJson(const CompareModelsSummary& s) {
  return {{"trials", s.trials},
          {"correct", s.correct},
          {"recognition_rate", Nullable(s.recognition_rate)},
          {"median_translation_error_m", Nullable(s.median_translation_error_m)},
          {"median_rotation_error_deg", Nullable(s.median_rotation_error_deg)}};
}
CompareModelsSummary CompareFromJson(const json& j) {
  CompareModelsSummary s;
  s.trials = j.at("trials").get<int>();
  s.correct = j.at("correct").get<int>();
  s.recognition_rate = FromNullable(j.at("recognition_rate"));
  s.median_translation_error_m = FromNullable(j.at("median_translation_error_m"));
  s.median_rotation_error_deg = FromNullable(j.at("median_rotation_error_deg"));
  return s;
}

json ReadSavedJson(const fs::path& path) {
  try {
    return json::parse(ReadFileContents(path));
  } catch (const json::exception& e) {
    throw InputError(
        path, std::string("unreadable (delete the work folder or use --force): ") + e.what());
  }
}

std::string Pad(std::string text, std::size_t n) {
  if (text.size() < n) text.append(n - text.size(), ' ');
  return text;
}

// The figures of one run that no threshold gates but that could be computed: the table shows them
// too (threshold "-"), so that it is the run's summary, not only its verdict.
bool Ungated(const ThresholdSpec& spec, const RecognizerRun& run,
             const std::vector<GateCheck>& checks) {
  const bool gated = std::any_of(checks.begin(), checks.end(), [&](const GateCheck& c) {
    return c.recognizer == run.name && c.threshold == spec.key;
  });
  return !gated && std::isfinite(Figure(spec.key, run.evaluation, run.comparison));
}

void PrintGate(const RunSuiteSummary& summary, bool side_by_side, std::ostream& out) {
  if (!side_by_side) {
    const RecognizerRun& run = summary.runs.front();
    std::vector<const ThresholdSpec*> ungated;
    for (const ThresholdSpec& spec : kThresholds)
      if (Ungated(spec, run, summary.checks)) ungated.push_back(&spec);
    std::size_t width = 6;
    for (const GateCheck& check : summary.checks)
      width = std::max(width, check.threshold.size() + check.figure.size() + 3);
    for (const ThresholdSpec* spec : ungated)
      width = std::max(width, std::string(spec->figure).size());
    out << "\n"
        << Pad("figure", width) << " | " << Pad("value", 10) << " | " << Pad("threshold", 12)
        << " | result\n";
    out << std::string(width, '-') << "-|-" << std::string(10, '-') << "-|-" << std::string(12, '-')
        << "-|-------\n";
    for (const GateCheck& check : summary.checks) {
      out << Pad(check.figure + " (" + check.threshold + ")", width) << " | "
          << Pad(FormatValue(check.value), 10) << " | " << Pad(Limit(check), 12) << " | "
          << (check.passed ? "pass" : "FAIL") << "\n";
    }
    for (const ThresholdSpec* spec : ungated)
      out << Pad(spec->figure, width) << " | "
          << Pad(FormatValue(Figure(spec->key, run.evaluation, run.comparison)), 10) << " | "
          << Pad("-", 12) << " |\n";
  } else {
    // Several recognizers: one row per figure, one column per recognizer, each cell the value and
    // its verdict against that recognizer's threshold ("-" where none gates it).
    std::vector<const ThresholdSpec*> rows;
    for (const ThresholdSpec& spec : kThresholds) {
      const bool shown =
          std::any_of(summary.runs.begin(), summary.runs.end(), [&](const RecognizerRun& run) {
            return Ungated(spec, run, summary.checks) ||
                   std::any_of(summary.checks.begin(), summary.checks.end(),
                               [&](const GateCheck& c) {
                                 return c.recognizer == run.name && c.threshold == spec.key;
                               });
          });
      if (shown) rows.push_back(&spec);
    }
    std::size_t width = 6;
    for (const ThresholdSpec* spec : rows) width = std::max(width, std::strlen(spec->figure));
    const std::size_t cell = 22;
    out << "\n" << Pad("figure", width);
    for (const RecognizerRun& run : summary.runs) out << " | " << Pad(run.name, cell);
    out << "\n" << std::string(width, '-');
    for (std::size_t k = 0; k < summary.runs.size(); ++k) out << "-|-" << std::string(cell, '-');
    out << "\n";
    for (const ThresholdSpec* spec : rows) {
      out << Pad(spec->figure, width);
      for (const RecognizerRun& run : summary.runs) {
        const auto check =
            std::find_if(summary.checks.begin(), summary.checks.end(), [&](const GateCheck& c) {
              return c.recognizer == run.name && c.threshold == spec->key;
            });
        std::string text = FormatValue(Figure(spec->key, run.evaluation, run.comparison));
        if (check != summary.checks.end())
          text += " " + Limit(*check) + (check->passed ? " pass" : " FAIL");
        out << " | " << Pad(text, cell);
      }
      out << "\n";
    }
  }
  out << "\n"
      << (summary.all_passed ? "PASSED" : "FAILED") << ": " << summary.ThresholdsMet() << " of "
      << summary.checks.size() << " thresholds met";
  if (side_by_side) {
    out << " (";
    for (std::size_t k = 0; k < summary.runs.size(); ++k) {
      const std::string& name = summary.runs[k].name;
      const auto count = [&](bool only_passed) {
        return std::count_if(summary.checks.begin(), summary.checks.end(), [&](const GateCheck& c) {
          return c.recognizer == name && (!only_passed || c.passed);
        });
      };
      out << (k ? ", " : "") << name << " " << count(true) << " of " << count(false);
    }
    out << ")";
  }
  out << "\n";
  if (!summary.verdict_html.empty())
    out << "verdict: " << summary.verdict_html.string() << " (the gate, what fails and why)\n";
  if (!summary.report_html.empty()) out << "report: " << summary.report_html.string() << "\n";
}

// Test hook "debug_oracle": a perfect recognizer, one estimate at each ground-truth pose (score
// 1), so that the gate can be tested independently of how well the real recognizer does.
void WriteOracleResults(const fs::path& data_dir, const fs::path& out_csv) {
  const BopReader reader(data_dir);
  std::vector<BopResult> rows;
  for (int scene_id : reader.SceneIds("test")) {
    const BopScene scene = reader.ReadScene("test", scene_id);
    for (const auto& [im_id, gts] : scene.gt) {
      for (const BopGroundTruth& gt : gts) {
        BopResult row;
        row.scene_id = scene_id;
        row.im_id = im_id;
        row.obj_id = gt.obj_id;
        row.score = 1;
        row.cam_from_model = gt.cam_from_model;
        rows.push_back(row);
      }
    }
  }
  WriteBopResults(out_csv, rows);
}

}  // namespace

void RunSuiteOptions::Check() const {
  if (suite_path.empty()) throw InputError("SUITE.json: no suite file given");
  if (threads < 0) throw InputError("--threads: must be >= 0, got " + std::to_string(threads));
}

const SuiteStageResult* RunSuiteSummary::Stage(const std::string& name) const {
  for (const SuiteStageResult& stage : stages)
    if (stage.name == name) return &stage;
  return nullptr;
}

int RunSuiteSummary::ThresholdsMet() const {
  return static_cast<int>(
      std::count_if(checks.begin(), checks.end(), [](const GateCheck& c) { return c.passed; }));
}

std::string RunSuiteSummary::GateFailure() const {
  return "suite gate failed: " + std::to_string(ThresholdsMet()) + " of " +
         std::to_string(checks.size()) + " thresholds met";
}

void ValidateSuiteFile(const fs::path& suite_path) {
  std::ostringstream notes;
  internal::LoadSuite(suite_path, notes);
}

RunSuiteSummary RunSuite(const RunSuiteOptions& options, std::ostream& out) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const Suite suite = internal::LoadSuite(options.suite_path, out);

  RunSuiteSummary summary;
  summary.work_dir = options.work_dir.empty()
                         ? fs::current_path() / "work" / options.suite_path.stem()
                         : fs::absolute(options.work_dir);
  std::error_code ec;
  fs::create_directories(summary.work_dir, ec);
  if (ec) throw InputError(summary.work_dir, "cannot create the work folder: " + ec.message());
  out << "suite " << options.suite_path.string() << ": " << suite.mesh_paths.size()
      << " objects, work folder " << summary.work_dir.string() << "\n";

  // The stages' own logs and progress bars go to out unless quiet.
  NullStream null_stream;
  std::ostream& log = options.quiet ? null_stream : out;
  std::ostream* log_ptr = options.quiet ? nullptr : &out;
  const std::string command_line = "posebench run " + options.suite_path.string();
  const std::string version = StageRunner::Version();

  StageRunner runner(summary.work_dir, options.force, out, summary);
  const json meshes = MeshFingerprints(suite);
  const json turntable_section = suite.raw.value("turntable", json::object());

  auto turntable_options = [&](const fs::path& out_dir, std::uint64_t seed,
                               double start_angle_deg) {
    pipelines::TurntableOptions t;
    t.mesh_paths = suite.mesh_paths;
    t.mesh_scale = suite.mesh_scale;
    t.out_dir = out_dir;
    t.elevations_deg = suite.turntable.elevations_deg;
    t.placements = suite.turntable.placements;
    t.sphere_orientations = suite.turntable.sphere_orientations;
    t.distance_m = suite.turntable.distance_m;
    t.frames_per_rev = suite.turntable.frames_per_rev;
    t.start_angle_deg = start_angle_deg;
    t.sensor = suite.turntable.sensor;
    t.seed = seed;
    t.background = suite.turntable.background;
    t.environment = suite.turntable.environment;
    t.random_lights = suite.turntable.random_lights;
    t.quiet = options.quiet;
    t.threads = options.threads;
    t.command_line = command_line;
    t.generator_version = version;
    return t;
  };
  auto turntable_inputs = [&](std::uint64_t seed, double start_angle_deg) {
    return json{{"meshes", meshes},
                {"mesh_scale", suite.mesh_scale},
                {"elevations_deg", suite.turntable.elevations_deg},
                {"distance_m", suite.turntable.distance_m},
                {"frames_per_rev", suite.turntable.frames_per_rev},
                {"start_angle_deg", start_angle_deg},
                {"sensor", suite.turntable.sensor},
                {"seed", seed},
                {"background", suite.turntable.background},
                {"environment", suite.turntable.environment},
                {"random_lights", suite.turntable.random_lights},
                {"suite_section", turntable_section}};
  };

  // An external recognizer (a "command") trains nothing: no turntable, no models.
  const std::vector<RecognizerSection>& recognizers = suite.recognizers;
  const std::size_t n_runs = recognizers.size();
  const bool any_trained = std::any_of(recognizers.begin(), recognizers.end(),
                                       [](const RecognizerSection& r) { return r.Trained(); });
  StageState train_data;
  if (any_trained)
    train_data = runner.Run("train_data", turntable_inputs(suite.turntable.seed, 0), {},
                            {"posebench.json"}, [&](const fs::path& tmp) {
                              pipelines::RunTurntable(
                                  turntable_options(tmp, suite.turntable.seed, 0), log_ptr);
                            });

  // Models, one folder per recognizer; recognizers of the same training settings (say, one
  // fused and one single frame) share the first one's folder.
  std::vector<StageState> models(n_runs);
  std::vector<std::string> training_keys(n_runs);
  for (std::size_t k = 0; k < n_runs; ++k) {
    const RecognizerSection& r = recognizers[k];
    if (!r.Trained()) continue;
    const json inputs = {
        {"method", r.method},
        {"word_ratio", r.word_ratio},
        {"sift_contrast_threshold", r.sift_contrast},
        {"min_votes", r.min_votes},
        {"calibration_every", r.calibration_every},
        {"calibrate_scenes", r.calibrate_scenes},
        {"calibrate_precision", r.calibrate_precision},
        {"shape_keypoints", r.shape_keypoints},
        {"vocabulary", DefaultVocabularyPath().string()},
        {"vocabulary_content", HashText(ReadFileContents(DefaultVocabularyPath()))},
        {"suite_section",
         suite.side_by_side ? json(nullptr) : suite.raw.value("recognizer", json::object())}};
    // (Only tang's record has its geometry and liu's its radius, so the other methods' stamps
    // stay as they were.)
    json keyed = inputs;
    if (r.method == "tang") keyed["tang_geometry"] = r.tang_geometry;
    if (r.method == "liu") keyed["liu_radius_fraction"] = r.liu_radius_fraction;
    training_keys[k] = keyed.dump();
    const auto same = std::find(training_keys.begin(), training_keys.begin() + k, training_keys[k]);
    if (same != training_keys.begin() + k) {
      models[k] = models[same - training_keys.begin()];
      out << "[" << r.Stage("models") << "] the same training as " << models[k].name << "\n";
      continue;
    }
    models[k] = runner.Run(r.Stage("models"), keyed, {&train_data}, {"models.json"},
                           [&](const fs::path& tmp) {
                             TrainOptions train;
                             train.data_dir = train_data.dir;
                             train.out_dir = tmp;
                             train.method = r.method;
                             train.word_ratio = r.word_ratio;
                             train.sift_contrast_threshold = r.sift_contrast;
                             train.min_votes = r.min_votes;
                             train.calibration_every = r.calibration_every;
                             train.fit_calibration.scenes = r.calibrate_scenes;
                             train.fit_calibration.target_precision = r.calibrate_precision;
                             train.shape_keypoints = r.shape_keypoints;
                             train.tang_geometry = r.tang_geometry;
                             train.liu.radius_fraction = r.liu_radius_fraction;
                             train.threads = options.threads;
                             train.quiet = options.quiet;
                             RunTrain(train, log_ptr);
                           });
  }

  summary.runs.resize(n_runs);
  for (std::size_t k = 0; k < n_runs; ++k) summary.runs[k].name = recognizers[k].Label();

  if (suite.compare) {
    const CompareSection& c = *suite.compare;
    const StageState compare_data =
        runner.Run("compare_data", turntable_inputs(c.turntable_seed, c.start_angle_deg), {},
                   {"posebench.json"}, [&](const fs::path& tmp) {
                     pipelines::RunTurntable(
                         turntable_options(tmp, c.turntable_seed, c.start_angle_deg), log_ptr);
                   });
    for (std::size_t k = 0; k < n_runs; ++k) {
      if (!recognizers[k].Mog()) continue;  // compare-models is the MoG methods' protocol
      const StageState compare = runner.Run(
          recognizers[k].Stage("compare"),
          {{"every", c.every},
           {"seed", c.seed},
           {"max_translation_m", c.max_translation_m},
           {"suite_section", suite.raw.at("compare")}},
          {&models[k], &compare_data}, {"summary.json", "compare.json"}, [&](const fs::path& tmp) {
            CompareModelsOptions compare_options;
            compare_options.models_dir = models[k].dir;
            compare_options.data_dir = compare_data.dir;
            compare_options.every = c.every;
            compare_options.seed = c.seed;
            compare_options.max_translation_m = c.max_translation_m;
            compare_options.out_json = tmp / "compare.json";
            compare_options.threads = options.threads;
            compare_options.quiet = options.quiet;
            const CompareModelsSummary result = RunCompareModels(compare_options, log);
            WriteFileAtomically(tmp / "summary.json", CompareToJson(result).dump(2) + "\n");
          });
      summary.runs[k].comparison = CompareFromJson(ReadSavedJson(compare.dir / "summary.json"));
    }
  }

  std::vector<StageState> reports(n_runs);
  StageState test_data;
  if (suite.test) {
    const TestSection& t = *suite.test;
    // The derived scene file sits in the work folder, outside the stage folder (the scene
    // generator wants an empty output folder); it is a function of the suite alone.
    const fs::path scene_file = summary.work_dir / "test_scene.json";
    sim::WriteSceneFile(scene_file, suite.derived_scene.dump(2) + "\n");
    json test_inputs = {{"scene", suite.derived_scene},
                        {"meshes", meshes},
                        {"scenes", t.scenes},
                        {"seed", t.seed ? json(*t.seed) : json(nullptr)}};
    if (t.occlusion_per_bin > 0)
      test_inputs["occlusion"] = {{"per_bin", t.occlusion_per_bin},
                                  {"max_candidates", t.occlusion_max_candidates}};
    test_data =
        runner.Run("test_data", test_inputs, {}, {"posebench.json"}, [&](const fs::path& tmp) {
          if (t.occlusion_per_bin > 0) {
            pipelines::OcclusionSweepOptions sweep;
            sweep.config_path = scene_file;
            sweep.out_dir = tmp;
            sweep.per_bin = t.occlusion_per_bin;
            sweep.max_candidates = t.occlusion_max_candidates;
            sweep.overwrite = true;  // the empty stage folder
            sweep.quiet = options.quiet;
            sweep.threads = options.threads;
            const OcclusionSweepSummary swept = pipelines::RunOcclusionSweep(sweep, log_ptr);
            // An incomplete sweep still gives frames: the report's bins show what it found.
            if (!swept.complete)
              out << "[test_data] note: the occlusion sweep filled not every bin within "
                  << t.occlusion_max_candidates << " candidates\n";
            return;
          }
          pipelines::SceneGenerationOptions scene;
          scene.config_path = scene_file;
          scene.out_dir = tmp;
          scene.scenes = t.scenes;
          scene.seed = t.seed;
          scene.quiet = options.quiet;
          scene.threads = options.threads;
          pipelines::GenerateScenes(scene, log_ptr);
        });
    for (std::size_t k = 0; k < n_runs; ++k) {
      const RecognizerSection& r = recognizers[k];
      const internal::RecognizeSettings& settings = r.recognize;
      const bool external = !r.Trained();
      const StageState results =
          runner.Run(r.Stage("results"),
                     {{"recognize_every", settings.recognize_every},
                      {"command", r.command},
                      {"single_frame", settings.single_frame},
                      {"min_score", settings.min_score},
                      {"verify", settings.verify},
                      {"min_fit", settings.min_fit},
                      {"learn", settings.learn},
                      {"debug_oracle", suite.debug_oracle}},
                     external ? std::vector<const StageState*>{&test_data}
                              : std::vector<const StageState*>{&models[k], &test_data},
                     {"results.csv"}, [&](const fs::path& tmp) {
                       if (suite.debug_oracle) {
                         WriteOracleResults(test_data.dir, tmp / "results.csv");
                         return;
                       }
                       RecognizeOptions recognize;
                       if (external) {
                         recognize.command = r.command;
                         recognize.command_dir = suite.file.parent_path();
                       } else {
                         recognize.models_dir = models[k].dir;
                       }
                       recognize.data_dir = test_data.dir;
                       recognize.out_csv = tmp / "results.csv";
                       recognize.recognize_every = settings.recognize_every;
                       recognize.single_frame = settings.single_frame;
                       recognize.min_score = settings.min_score;
                       recognize.verify = settings.verify;
                       if (settings.min_fit > 0) recognize.min_fit = settings.min_fit;
                       recognize.learn = settings.learn;
                       recognize.threads = options.threads;
                       recognize.quiet = options.quiet;
                       RunRecognize(recognize, log_ptr);
                     });
      const std::string report_name = r.Stage("report");
      reports[k] = runner.Run(
          report_name,
          {{"vsd", t.vsd}, {"overlays", t.overlays}, {"debug_offset_m", suite.debug_offset_m}},
          {&test_data, &results}, {"summary.json", "report.html"}, [&](const fs::path& tmp) {
            fs::path results_csv = results.dir / "results.csv";
            if (suite.debug_offset_m != 0) {
              // Test hook: a deliberately broken recognizer, every pose moved along the camera's
              // x axis, to show that the gate catches it.
              std::vector<BopResult> rows = ReadBopResults(results_csv);
              for (BopResult& row : rows) {
                row.cam_from_model = Pose(
                    row.cam_from_model.rotation(),
                    row.cam_from_model.translation() + Eigen::Vector3d(suite.debug_offset_m, 0, 0));
              }
              results_csv = tmp / "results_debug_offset.csv";
              WriteBopResults(results_csv, rows);
            }
            EvaluateOptions evaluate;
            evaluate.data_dir = test_data.dir;
            evaluate.results_csv = results_csv;
            evaluate.out_dir = tmp;
            evaluate.overlay_images = t.overlays;
            evaluate.vsd = t.vsd;
            evaluate.threads = options.threads;
            evaluate.quiet = options.quiet;
            // Its lines name the report folder by its final path, not the stage's temporary one.
            std::ostringstream evaluate_log;
            const EvaluateSummary result = RunEvaluate(evaluate, evaluate_log);
            std::string text = evaluate_log.str();
            const std::string from = tmp.string(), to = (summary.work_dir / report_name).string();
            for (std::size_t at = text.find(from); at != std::string::npos;
                 at = text.find(from, at + to.size()))
              text.replace(at, from.size(), to);
            log << text;
            WriteFileAtomically(tmp / "summary.json", EvaluateToJson(result).dump(2) + "\n");
          });
      summary.runs[k].evaluation = EvaluateFromJson(ReadSavedJson(reports[k].dir / "summary.json"));
      summary.runs[k].report_html = reports[k].dir / "report.html";
    }
  }

  summary.all_passed = true;
  for (std::size_t k = 0; k < n_runs; ++k) {
    const RecognizerRun& run = summary.runs[k];
    for (const Threshold& threshold : recognizers[k].thresholds) {
      const ThresholdSpec* spec = FindThreshold(threshold.key);
      // A compare-models threshold of the suite applies to the recognizers compare-models runs.
      if (spec->from_compare && !recognizers[k].Mog()) continue;
      GateCheck check;
      check.recognizer = run.name;
      check.threshold = threshold.key;
      check.figure = spec->figure;
      check.value = Figure(threshold.key, run.evaluation, run.comparison);
      check.limit = threshold.limit;
      check.is_minimum = spec->is_minimum;
      // NaN (no estimate at all, say) fails either way.
      check.passed = std::isfinite(check.value) &&
                     (spec->is_minimum ? check.value >= check.limit : check.value <= check.limit);
      summary.all_passed = summary.all_passed && check.passed;
      summary.checks.push_back(check);
    }
  }

  if (suite.test && suite.side_by_side) {
    // The page of them all: its stamp holds the gate's verdicts (it shows them), so new
    // thresholds redo it (milliseconds), nothing else.
    std::vector<eval::PeerRun> peers;
    std::vector<const StageState*> deps = {&test_data};
    json gates = json::array();
    for (std::size_t k = 0; k < n_runs; ++k) {
      eval::PeerRun peer;
      peer.name = summary.runs[k].name;
      peer.report_dir = reports[k].dir;
      int met = 0, total = 0;
      for (const GateCheck& check : summary.checks)
        if (check.recognizer == peer.name) ++total, met += check.passed;
      peer.gate_passed = met == total;
      if (total > 0)
        peer.gate = std::string(peer.gate_passed ? "pass" : "FAIL") + " (" + std::to_string(met) +
                    " of " + std::to_string(total) + ")";
      gates.push_back({{"name", peer.name}, {"gate", peer.gate}});
      peers.push_back(peer);
      deps.push_back(&reports[k]);
    }
    const StageState page = runner.Run(
        "peers", {{"recognizers", gates}}, deps, {"report.html", "peers.json"},
        [&](const fs::path& tmp) {
          eval::PeersOptions peers_options;
          peers_options.out_dir = tmp;
          peers_options.page_dir = summary.work_dir / "peers";
          peers_options.title = "posebench run " + options.suite_path.filename().string() + ": " +
                                std::to_string(n_runs) + " recognizers side by side";
          for (std::size_t i = 0; i < suite.object_names.size(); ++i)
            peers_options.object_names[static_cast<int>(i) + 1] = suite.object_names[i];
          eval::WritePeersReport(peers, peers_options);
        });
    summary.report_html = page.dir / "report.html";
  } else if (suite.test) {
    summary.report_html = summary.runs.front().report_html;
  }

  if (suite.test) {
    // The gate's page, rewritten every run: it shows the thresholds of this run.
    std::vector<fs::path> report_dirs;
    for (const StageState& report : reports) report_dirs.push_back(report.dir);
    summary.verdict_html = summary.work_dir / "verdict.html";
    WriteFileAtomically(
        summary.verdict_html,
        VerdictHtml(suite, summary, report_dirs,
                    suite.side_by_side ? summary.report_html : fs::path(), summary.verdict_html));
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  PrintGate(summary, suite.side_by_side, out);
  char line[64];
  std::snprintf(line, sizeof(line), "%.1f s", summary.seconds);
  out << "total " << line << "\n";
  return summary;
}

}  // namespace posebench::pipelines
