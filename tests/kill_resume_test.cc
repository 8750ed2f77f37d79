// Kill and resume, as a user meets it (issue 25): a job is killed with SIGKILL at a reproducible
// point (POSEBENCH_TEST_KILL_AFTER_WRITES, core/README.md: right after its N-th temporary file is
// written, before the rename), then run again (turntable --resume; scene and run resume by
// themselves). The resumed output must equal an uninterrupted run's byte for byte, with no
// temporary or partial folder left. The kill points spread over each job's whole run.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::RunPosebench;
using testing::ShellQuoted;
using testing::TempDir;

constexpr int kTrials = 10;
constexpr int kSuiteTrials = 3;  // a suite run is 5 s; three kills still cover three stages

// Runs the command, killed after its n-th write.
CommandResult RunKilledAfter(const std::string& arguments, int n) {
  setenv("POSEBENCH_TEST_KILL_AFTER_WRITES", std::to_string(n).c_str(), 1);
  const CommandResult result = RunPosebench(arguments);
  unsetenv("POSEBENCH_TEST_KILL_AFTER_WRITES");
  return result;
}

// The shell reports a child killed by signal 9 as 128 + 9 (RunPosebench: -1 when the shell itself
// did not exit normally).
bool WasKilled(const CommandResult& result) {
  return result.exit_code == 128 + 9 || result.exit_code == -1;
}

// Files whose content may differ between two correct runs, and how: `mask` rewrites a file's
// bytes before comparison (paths of the run's own folder, timings).
using Masker = std::string (*)(const std::string& relative, const std::string& bytes,
                               const fs::path& root);

std::string Unmasked(const std::string&, const std::string& bytes, const fs::path&) {
  return bytes;
}

// Everything under root (relative path -> masked bytes); fails on a leftover temporary or a
// partial folder of the suite runner.
std::map<std::string, std::string> Tree(const fs::path& root, Masker mask) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    const std::string relative = fs::relative(entry.path(), root).string();
    EXPECT_FALSE(IsAtomicTemporary(entry.path())) << "leftover temporary " << relative;
    EXPECT_EQ(relative.find(".partial"), std::string::npos) << "leftover " << relative;
    EXPECT_EQ(relative.find(".old"), std::string::npos) << "leftover " << relative;
    if (entry.is_regular_file())
      files[relative] = mask(relative, ReadFileContents(entry.path()), root);
  }
  return files;
}

void ExpectSameTree(const fs::path& expected_root, const fs::path& actual_root, Masker mask,
                    const std::string& trial) {
  const auto expected = Tree(expected_root, mask);
  const auto actual = Tree(actual_root, mask);
  ASSERT_EQ(expected.size(), actual.size()) << trial << ": file counts differ";
  int differing = 0;
  for (const auto& [name, bytes] : expected) {
    const auto it = actual.find(name);
    if (it == actual.end()) {
      ADD_FAILURE() << trial << ": " << name << " missing after resume";
    } else if (it->second != bytes && ++differing <= 5) {
      ADD_FAILURE() << trial << ": " << name << " differs after resume";
    }
  }
  EXPECT_EQ(differing, 0) << trial;
}

// The write counts to kill at: spread over a run of `writes` writes, the first and the last
// included, shifted by the run's seed so that runs with other seeds try other points.
std::vector<int> KillPoints(int writes, int trials) {
  std::vector<int> points;
  const int shift = int(testing::TestSeed() % 7);
  for (int k = 0; k < trials; ++k)
    points.push_back(
        std::clamp(1 + shift + int(std::int64_t(k) * (writes - 2) / (trials - 1)), 1, writes - 1));
  return points;
}

// How many files a job writes, at least (each is written once or more).
int FileCount(const fs::path& root) {
  int count = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root)) count += entry.is_regular_file();
  return count;
}

// turntable records its own command line in posebench.json; the resumed one says --resume and
// names another folder.
std::string WithoutCommandLine(const std::string& relative, const std::string& bytes,
                               const fs::path&) {
  if (relative != "posebench.json") return bytes;
  nlohmann::json content = nlohmann::json::parse(bytes);
  content.erase("command_line");
  return content.dump();
}

TEST(KillResumeTest, TurntableResumesByteIdenticallyAfterKills) {
  TempDir dir;
  const std::string meshes =
      " --mesh " + ShellQuoted(testing::SourceDir() / "meshes" / "obj_01_box.glb") + " --mesh " +
      ShellQuoted(testing::SourceDir() / "meshes" / "obj_05_mug.glb");
  // 30 frames a scene: past the first 24-frame batch, so kills fall before, at and after a
  // flush; 4 scenes on two workers, so a kill catches two scenes in flight.
  auto command = [&](const fs::path& out) {
    return "turntable" + meshes + " --out " + ShellQuoted(out) +
           " --width 160 --height 120 --fx 131.25 --fy 131.25 --frames-per-rev 30"
           " --elevations 30,60 --threads 2 --quiet";
  };
  const CommandResult reference = RunPosebench(command(dir / "reference"));
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  const int files = FileCount(dir / "reference");
  for (int n : KillPoints(files, kTrials)) {
    const std::string trial =
        "killed after write " + std::to_string(n) + " of >= " + std::to_string(files);
    const fs::path out = dir / ("killed_" + std::to_string(n));
    ASSERT_TRUE(WasKilled(RunKilledAfter(command(out), n))) << trial;
    // What a user does after a kill, wherever it fell (before the first file was complete, the
    // folder holds only a temporary, and --resume starts afresh).
    const CommandResult resumed = RunPosebench(command(out) + " --resume");
    ASSERT_EQ(resumed.exit_code, 0) << trial << ": " << resumed.err;
    ExpectSameTree(dir / "reference", out, WithoutCommandLine, trial);
    fs::remove_all(out);
  }
}

TEST(KillResumeTest, SceneGenerationResumesByteIdenticallyAfterKills) {
  TempDir dir;
  testing::WriteFile(dir / "scene.json", R"({
    "seed": 7,
    "objects": [{"name": "obj_01_box"}, {"name": "obj_02_can"}, {"name": "obj_05_mug"}],
    "support": {"table": {"size_m": [1.0, 0.8], "texture": "checker"}},
    "drop": {"region_m": [[-0.12, -0.1], [0.12, 0.1]], "height_m": [0.03, 0.2]},
    "camera": {"orbit": {"elevations_deg": [45], "azimuths_deg": [0, 120, 240], "distance_m": 0.8}},
    "sensor": {"profile": "kinect_v1", "width_px": 160, "height_px": 120, "fx": 131.25,
               "fy": 131.25}})");
  auto command = [&](const fs::path& out) {
    return "scene --config " + ShellQuoted(dir / "scene.json") + " --out " + ShellQuoted(out) +
           " --scenes 3 --quiet";
  };
  const CommandResult reference = RunPosebench(command(dir / "reference"));
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  const int files = FileCount(dir / "reference");
  for (int n : KillPoints(files, kTrials)) {
    const std::string trial = "killed after write " + std::to_string(n);
    const fs::path out = dir / ("killed_" + std::to_string(n));
    ASSERT_TRUE(WasKilled(RunKilledAfter(command(out), n))) << trial;
    const CommandResult resumed = RunPosebench(command(out));  // scene resumes by itself
    ASSERT_EQ(resumed.exit_code, 0) << trial << ": " << resumed.err;
    ExpectSameTree(dir / "reference", out, Unmasked, trial);
    fs::remove_all(out);
  }
}

// A suite's outputs hold its work folder's path and the recognizer's timings; both are masked.
// The recognizer's stage timings and the report page (which shows them) are left out.
std::string WithoutPathsAndTimes(const std::string& relative, const std::string& bytes,
                                 const fs::path& root) {
  if (relative.ends_with("results_stages.json") || relative.ends_with("report.html")) return "";
  std::string text = bytes;
  const std::string root_text = root.string();
  for (size_t at = text.find(root_text); at != std::string::npos; at = text.find(root_text, at + 6))
    text.replace(at, root_text.size(), "<work>");
  if (relative.ends_with(".csv")) {
    // results.csv: the last column is the time per image.
    return std::regex_replace(text, std::regex(",[^,\n]*\n"), ",<time>\n");
  }
  if (relative.ends_with(".json")) {
    // Timings: keys with "time", "_s_per_" or ending in "_s" (seconds).
    return std::regex_replace(
        text,
        std::regex("(\"(?:[a-z_]*time[a-z_]*|[a-z_]*_s_per_[a-z_]*|[a-z_]*_s)\": )[-0-9.e+]+"),
        "$1<time>");
  }
  return text;
}

TEST(KillResumeTest, SuiteRunnerResumesAfterKills) {
  TempDir dir;
  testing::WriteFile(dir / "suite.json", R"({
    "description": "kill and resume",
    "objects": ["obj_01_box", "obj_02_can"],
    "turntable": {"elevations_deg": [45], "frames_per_rev": 8, "distance_m": 0.8, "seed": 7,
                  "sensor": "kinect_v1", "background": "none"},
    "recognizer": {"method": "mopg", "word_ratio": 1.0, "sift_contrast": 0.04},
    "test": {"scene_file": ")" + (testing::SourceDir() / "scenes" / "demo.json").string() +
                                             R"(", "scenes": 1, "seed": 11, "vsd": false,
             "overlays": 1, "min_score": 0.3},
    "thresholds": {"min_ar_bop19": 0.0}})");
  auto command = [&](const fs::path& work) {
    return "run " + ShellQuoted(dir / "suite.json") + " --work " + ShellQuoted(work) + " --quiet";
  };
  const CommandResult reference = RunPosebench(command(dir / "reference"));
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  const int files = FileCount(dir / "reference");
  for (int n : KillPoints(files, kSuiteTrials)) {
    const std::string trial = "killed after write " + std::to_string(n);
    const fs::path work = dir / ("killed_" + std::to_string(n));
    ASSERT_TRUE(WasKilled(RunKilledAfter(command(work), n))) << trial;
    const CommandResult resumed = RunPosebench(command(work));
    ASSERT_EQ(resumed.exit_code, 0) << trial << ": " << resumed.err;
    ExpectSameTree(dir / "reference", work, WithoutPathsAndTimes, trial);
    fs::remove_all(work);
  }
}

}  // namespace
}  // namespace posebench
