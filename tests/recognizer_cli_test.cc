// The MoG recognizer end to end through the CLI, as its users run it: turntable sequences of a
// few default objects, `posebench train` (both methods), `posebench compare-models` (seed 000's
// protocol), `posebench recognize` and `posebench evaluate`, and the bad inputs of issue 5.
// Thresholds are loose enough for the CI time (small sequences) and tight enough that a broken
// part (lift, words, mixtures, correlation, modes, thresholds) fails them: chance is 1 in 3.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/bop/results_csv.h"
#include "core/util.h"
#include "recognizer/vocabulary/vocabulary.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::RunPosebench;
using testing::TempDir;

std::string Meshes() {
  std::string text;
  for (const char* name : {"obj_01_box", "obj_06_box", "obj_09_jar"})
    text.append(" --mesh ")
        .append(
            testing::ShellQuoted(testing::SourceDir() / "meshes" / (std::string(name) + ".glb")));
  return text;
}

void ExpectInputError(const std::string& arguments, const std::string& needle) {
  const CommandResult r = RunPosebench(arguments);
  EXPECT_EQ(r.exit_code, 2) << arguments << "\nstdout: " << r.out << "\nstderr: " << r.err;
  ASSERT_FALSE(r.err.empty()) << arguments;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "stderr: " << r.err;
}

// Two sequences of three objects (the second: another seed, the table turned by half a step) and
// models of both methods, made once for the whole suite.
class RecognizerCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("posebench_recognizer_cli");
    const std::string common =
        Meshes() + " --frames-per-rev 24 --elevations 30,55 --distance 0.7 --quiet";
    CommandResult r =
        RunPosebench("turntable" + common + " --out " + testing::ShellQuoted(*dir_ / "train"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = RunPosebench("turntable" + common + " --seed 1 --start-angle 7.5 --out " +
                     testing::ShellQuoted(*dir_ / "second"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* method : {"mopg", "mog6d"}) {
      r = RunPosebench("train --calibrate-scenes 0 --quiet --data " +
                       testing::ShellQuoted(*dir_ / "train") + " --method " + method + " --out " +
                       testing::ShellQuoted(*dir_ / (std::string("models_") + method)));
      ASSERT_EQ(r.exit_code, 0) << r.err;
      train_output_[method] = r.out;
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Dir() { return dir_->path(); }

  static TempDir* dir_;
  static std::map<std::string, std::string> train_output_;
};
TempDir* RecognizerCliTest::dir_ = nullptr;
std::map<std::string, std::string> RecognizerCliTest::train_output_;

// The obj_id of a results file's best-scoring row, -1 when it has none.
int BestObjId(const fs::path& csv) {
  const BopResult* best = nullptr;
  const std::vector<BopResult> rows = ReadBopResults(csv);
  for (const auto& row : rows)
    if (!best || row.score > best->score) best = &row;
  return best ? best->obj_id : -1;
}

// The share of the images of scenes 1, 3 and 5 of `data`'s train split (one object each) whose
// best-scoring row in `csv` names the right object within 1 cm.
double CorrectShare(const fs::path& csv, const fs::path& data) {
  int images = 0, correct = 0;
  const std::vector<BopResult> rows = ReadBopResults(csv);
  for (int scene_id : {1, 3, 5}) {
    const nlohmann::json gt =
        nlohmann::json::parse(testing::ReadFile(data / "train" / Id06(scene_id) / "scene_gt.json"));
    for (const auto& [im_id, annotations] : gt.items()) {
      ++images;
      const BopResult* best = nullptr;
      for (const auto& row : rows)
        if (row.scene_id == scene_id && row.im_id == std::stoi(im_id) &&
            (!best || row.score > best->score))
          best = &row;
      if (!best || best->obj_id != annotations[0]["obj_id"].get<int>()) continue;
      const auto& t = annotations[0]["cam_t_m2c"];  // mm
      const Eigen::Vector3d truth_m(t[0].get<double>(), t[1].get<double>(), t[2].get<double>());
      correct += (best->cam_from_model.translation() - 1e-3 * truth_m).norm() < 0.01;
    }
  }
  return double(correct) / images;
}

// A results file's rows without the time column (of one scene when scene_id > 0), to compare runs.
std::string RowsWithoutTime(const fs::path& csv, int scene_id = 0) {
  std::ostringstream text;
  for (const BopResult& row : ReadBopResults(csv))
    if (scene_id <= 0 || row.scene_id == scene_id)
      text << row.scene_id << " " << row.im_id << " " << row.obj_id << " " << row.score << " "
           << row.cam_from_model.ToMatrix() << "\n";
  return text.str();
}

struct CompareFigures {
  int correct = -1, trials = -1;
  double median_translation_mm = -1, median_rotation_deg = -1;
};

CompareFigures ParseCompare(const std::string& out) {
  CompareFigures f;
  std::smatch m;
  if (std::regex_search(out, m, std::regex(R"(recognition rate: (\d+) / (\d+))"))) {
    f.correct = std::stoi(m[1]);
    f.trials = std::stoi(m[2]);
  }
  if (std::regex_search(
          out, m,
          std::regex(
              R"(translation error mean [-0-9.]+ mm, std [-0-9.]+ mm, median ([-0-9.]+) mm)")))
    f.median_translation_mm = std::stod(m[1]);
  if (std::regex_search(
          out, m,
          std::regex(
              R"(rotation error mean [-0-9.]+ deg, std [-0-9.]+ deg, median ([-0-9.]+) deg)")))
    f.median_rotation_deg = std::stod(m[1]);
  return f;
}

TEST_F(RecognizerCliTest, TrainWritesModelsWithTheirSize) {
  for (const char* method : {"mopg", "mog6d"}) {
    const fs::path models = Dir() / (std::string("models_") + method);
    for (int obj_id = 1; obj_id <= 3; ++obj_id) {
      const std::string name = "obj_" + Id06(obj_id) + ".pbmodel";
      ASSERT_TRUE(fs::exists(models / name)) << name;
      EXPECT_LT(fs::file_size(models / name), 1u << 20) << "a model is over 1 MB";
    }
    EXPECT_TRUE(fs::exists(models / "vocabulary.pbvocab"));
    const nlohmann::json manifest =
        nlohmann::json::parse(testing::ReadFile(models / "models.json"));
    EXPECT_EQ(manifest["method"], method);
    ASSERT_EQ(manifest["objects"].size(), 3u);
    for (const auto& object : manifest["objects"]) {
      EXPECT_GT(object["votes"].get<int>(), 50) << object.dump();
      EXPECT_GT(object["alpha"].get<double>(), 0) << object.dump();
    }
    EXPECT_NE(train_output_[method].find("frames/s"), std::string::npos) << train_output_[method];
  }
}

TEST_F(RecognizerCliTest, CompareModelsRecognizesAndLocalizes) {
  for (const char* method : {"mopg", "mog6d"}) {
    const CommandResult r =
        RunPosebench("compare-models --quiet --every 4 --models " +
                     testing::ShellQuoted(Dir() / (std::string("models_") + method)) + " --data " +
                     testing::ShellQuoted(Dir() / "second") + " --json " +
                     testing::ShellQuoted(Dir() / "compare.json"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const CompareFigures f = ParseCompare(r.out);
    ASSERT_EQ(f.trials, 12) << r.out;  // 3 objects x 4 disjoint evaluation models
    // mopg is the SE(3)-correct variant and must do better than chance by far; mog6d, the
    // Euclidean one, confuses the two boxes more often (measured: 12/12 and 8/12 here).
    EXPECT_GE(f.correct, std::string(method) == "mopg" ? 10 : 7) << method << "\n" << r.out;
    EXPECT_LT(f.median_translation_mm, 10) << method << "\n" << r.out;
    EXPECT_LT(f.median_rotation_deg, 5) << method << "\n" << r.out;
    EXPECT_NE(r.out.find("confusion matrix"), std::string::npos);
    EXPECT_TRUE(fs::exists(Dir() / "compare.json"));
  }
}

TEST_F(RecognizerCliTest, RecognizeFindsEachObjectInItsSequenceAndEvaluateScoresIt) {
  const fs::path csv = Dir() / "results.csv";
  CommandResult r =
      RunPosebench("recognize --quiet --recognize-every 8 --split train --scenes 1,3,5 --models " +
                   testing::ShellQuoted(Dir() / "models_mopg") + " --data " +
                   testing::ShellQuoted(Dir() / "second") + " --out " + testing::ShellQuoted(csv));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<BopResult> rows = ReadBopResults(csv);
  ASSERT_FALSE(rows.empty()) << r.out;
  // Scenes 1, 3, 5 are the first elevation of objects 1, 2, 3 (turntable order): the best
  // detection of each scene's last image is that object.
  for (int scene_id : {1, 3, 5}) {
    const BopResult* best = nullptr;
    for (const auto& row : rows)
      if (row.scene_id == scene_id && row.im_id == 23 && (!best || row.score > best->score))
        best = &row;
    ASSERT_NE(best, nullptr) << "no detection in scene " << scene_id;
    EXPECT_EQ(best->obj_id, (scene_id - 1) / 2 + 1) << "scene " << scene_id;
  }
  r = RunPosebench("evaluate --quiet --no-vsd --split train --data " +
                   testing::ShellQuoted(Dir() / "second") + " --results " +
                   testing::ShellQuoted(csv) + " --out " + testing::ShellQuoted(Dir() / "report"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json metrics =
      nlohmann::json::parse(testing::ReadFile(Dir() / "report" / "metrics.json"));
  EXPECT_TRUE(fs::exists(Dir() / "report" / "report.html"));
  EXPECT_FALSE(metrics.empty());
}

// Incremental learning through the CLI: recognize --learn folds the confirmed detections into the
// models and --save-models writes them; the folder is a models folder like train's. Its flags are
// refused where they mean nothing, before anything runs.
TEST_F(RecognizerCliTest, RecognizeLearnsAndSavesTheLearnedModels) {
  TempDir dir;
  const std::string scenes = " --quiet --split train --scenes 1,3,5 --data " +
                             testing::ShellQuoted(Dir() / "second") + " --models ";
  CommandResult r =
      RunPosebench("recognize --learn" + scenes + testing::ShellQuoted(Dir() / "models_mopg") +
                   " --save-models " + testing::ShellQuoted(dir / "learned") + " --out " +
                   testing::ShellQuoted(dir / "learn.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(r.out, m, std::regex(R"(learned (\d+) votes from (\d+) detections)")))
      << r.out;
  const int votes = std::stoi(m[1]), detections = std::stoi(m[2]);
  EXPECT_GT(votes, 0);
  EXPECT_GE(detections, 3) << "each scene shows its object, found with a high fit";
  const nlohmann::json manifest =
      nlohmann::json::parse(testing::ReadFile(dir / "learned" / "models.json"));
  EXPECT_EQ(manifest["learned"]["votes"].get<int>(), votes);
  EXPECT_EQ(manifest["method"], "mopg");
  const nlohmann::json trained =
      nlohmann::json::parse(testing::ReadFile(Dir() / "models_mopg" / "models.json"));
  int trained_votes = 0, learned_votes = 0;
  for (const auto& o : trained["objects"]) trained_votes += o["votes"].get<int>();
  for (const auto& o : manifest["learned"]["objects"]) learned_votes += o["votes"].get<int>();
  EXPECT_EQ(learned_votes, trained_votes + votes);
  // The learned folder is a models folder.
  r = RunPosebench("recognize" + scenes + testing::ShellQuoted(dir / "learned") + " --out " +
                   testing::ShellQuoted(dir / "again.csv"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(ReadBopResults(dir / "again.csv").empty());

  const std::string models = testing::ShellQuoted(Dir() / "models_mopg");
  const std::string out = " --out " + testing::ShellQuoted(dir / "bad.csv");
  ExpectInputError("recognize --learn --no-verify" + scenes + models + out, "--learn");
  ExpectInputError("recognize --learn-min-fit 0.8" + scenes + models + out, "--learn-min-fit");
  ExpectInputError("recognize --learn --learn-min-fit 1.5" + scenes + models + out,
                   "--learn-min-fit: must be in (0, 1]");
  ExpectInputError(
      "recognize --save-models " + testing::ShellQuoted(dir / "x") + scenes + models + out,
      "--save-models");
  ExpectInputError("recognize --learn --save-models " + testing::ShellQuoted(dir / "learned") +
                       scenes + models + out,
                   "not empty");
  EXPECT_FALSE(fs::exists(dir / "bad.csv"));
}

// New objects join a models folder without retraining the others (train --add-to): with the
// folder's vocabulary, settings and threshold scale, and they are found like the others.
TEST_F(RecognizerCliTest, TrainAddToAddsObjectsToAModelsFolder) {
  TempDir dir;
  const std::string data = " --quiet --data " + testing::ShellQuoted(Dir() / "train");
  CommandResult r = RunPosebench("train --calibrate-scenes 0 --objects 1,2" + data + " --out " +
                                 testing::ShellQuoted(dir / "two"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunPosebench("train --calibrate-scenes 0 --objects 3 --add-to " +
                   testing::ShellQuoted(dir / "two") + data + " --out " +
                   testing::ShellQuoted(dir / "three"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("added 1 mopg models to the 2 of"), std::string::npos) << r.out;
  const nlohmann::json two = nlohmann::json::parse(testing::ReadFile(dir / "two" / "models.json"));
  const nlohmann::json three =
      nlohmann::json::parse(testing::ReadFile(dir / "three" / "models.json"));
  ASSERT_EQ(three["objects"].size(), 3u);
  EXPECT_EQ(three["objects"][2]["obj_id"], 3);
  EXPECT_EQ(three["added"][0]["obj_ids"], nlohmann::json::array({3}));
  EXPECT_EQ(three["kappa"], two["kappa"]);
  // alpha = kappa * complexity, as calibration sets it for the others.
  EXPECT_NEAR(three["objects"][2]["alpha"].get<double>(),
              two["kappa"].get<double>() * three["objects"][2]["components"].get<double>(),
              1e-9 * three["objects"][2]["alpha"].get<double>());
  EXPECT_TRUE(testing::ReadFile(dir / "three" / "obj_000001.pbmodel") ==
              testing::ReadFile(dir / "two" / "obj_000001.pbmodel"))
      << "the folder's models are not kept as they were";
  // Scene 5 shows object 3: the added model finds it.
  const fs::path csv = dir / "r.csv";
  r = RunPosebench("recognize --quiet --split train --scenes 5 --models " +
                   testing::ShellQuoted(dir / "three") + " --data " +
                   testing::ShellQuoted(Dir() / "second") + " --out " + testing::ShellQuoted(csv));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(BestObjId(csv), 3);

  ExpectInputError("train --calibrate-scenes 0 --objects 2 --add-to " +
                       testing::ShellQuoted(dir / "two") + data + " --out " +
                       testing::ShellQuoted(dir / "again"),
                   "already holds obj_id 2");
  ExpectInputError("train --calibrate-scenes 0 --objects 3 --method mog6d --add-to " +
                       testing::ShellQuoted(dir / "two") + data + " --out " +
                       testing::ShellQuoted(dir / "again"),
                   "drop --method");
  ExpectInputError("train --calibrate-scenes 0 --objects 3 --add-to " +
                       testing::ShellQuoted(dir / "nothing") + data + " --out " +
                       testing::ShellQuoted(dir / "again"),
                   "not a models folder");
  EXPECT_FALSE(fs::exists(dir / "again"));
}

// Seed 001's global features: models trained with them hold the global words, say so in
// models.json, and recognize and compare-models describe scenes the same way (the object of each
// scene is still found).
TEST_F(RecognizerCliTest, GlobalFeaturesTrainRecognizeAndCompare) {
  TempDir dir;
  CommandResult r = RunPosebench(
      "train --calibrate-scenes 0 --quiet --global-features --objects 1,3 --data " +
      testing::ShellQuoted(Dir() / "train") + " --out " + testing::ShellQuoted(dir / "global"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json manifest =
      nlohmann::json::parse(testing::ReadFile(dir / "global" / "models.json"));
  EXPECT_EQ(manifest["global_features"], true);
  r = RunPosebench("compare-models --quiet --every 6 --models " +
                   testing::ShellQuoted(dir / "global") + " --data " +
                   testing::ShellQuoted(Dir() / "second"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(ParseCompare(r.out).correct, 0) << r.out;
  const fs::path csv = dir / "r.csv";
  r = RunPosebench("recognize --quiet --split train --scenes 5 --models " +
                   testing::ShellQuoted(dir / "global") + " --data " +
                   testing::ShellQuoted(Dir() / "second") + " --out " + testing::ShellQuoted(csv));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(BestObjId(csv), 3);
  // A folder cannot mix models with and without them.
  fs::copy_file(Dir() / "models_mopg" / "obj_000002.pbmodel",
                dir / "global" / "obj_000002.pbmodel");
  ExpectInputError("recognize --quiet --split train --scenes 5 --models " +
                       testing::ShellQuoted(dir / "global") + " --data " +
                       testing::ShellQuoted(Dir() / "second") + " --out " +
                       testing::ShellQuoted(dir / "bad.csv"),
                   "trained with other settings");
  ExpectInputError("train --calibrate-scenes 0 --quiet --global-features --add-to " +
                       testing::ShellQuoted(Dir() / "models_mopg") + " --data " +
                       testing::ShellQuoted(Dir() / "train") + " --out " +
                       testing::ShellQuoted(dir / "x"),
                   "drop --global-features");
}

// Keypoints from shape: models trained with them say so in models.json and log their votes,
// recognize describes scenes the same way (the object of each scene is still found), and ppf
// refuses the flag.
TEST_F(RecognizerCliTest, ShapeKeypointsTrainAndRecognize) {
  TempDir dir;
  CommandResult r = RunPosebench(
      "train --calibrate-scenes 0 --quiet --shape-keypoints --objects 1,3 --data " +
      testing::ShellQuoted(Dir() / "train") + " --out " + testing::ShellQuoted(dir / "shape"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(testing::Contains(r.err + r.out, "from shape)")) << r.err << r.out;
  const nlohmann::json manifest =
      nlohmann::json::parse(testing::ReadFile(dir / "shape" / "models.json"));
  EXPECT_EQ(manifest["shape_keypoints"], true);
  const fs::path csv = dir / "r.csv";
  r = RunPosebench("recognize --quiet --split train --scenes 5 --models " +
                   testing::ShellQuoted(dir / "shape") + " --data " +
                   testing::ShellQuoted(Dir() / "second") + " --out " + testing::ShellQuoted(csv));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(BestObjId(csv), 3);
  ExpectInputError("train --method ppf --quiet --shape-keypoints --data " +
                       testing::ShellQuoted(Dir() / "train") + " --out " +
                       testing::ShellQuoted(dir / "ppf"),
                   "--shape-keypoints: a setting of the MoG methods");
  EXPECT_FALSE(fs::exists(dir / "ppf"));
}

// The point-pair-feature method through the same commands: trained from the dataset's meshes
// alone, it finds each turntable object from its depth, and its folder refuses MoG-only flags.
TEST_F(RecognizerCliTest, PpfTrainsFromMeshesAndRecognizesThroughTheSameCommands) {
  const fs::path models = Dir() / "models_ppf";
  CommandResult r = RunPosebench("train --calibrate-scenes 0 --quiet --method ppf --data " +
                                 testing::ShellQuoted(Dir() / "train") + " --out " +
                                 testing::ShellQuoted(models));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json manifest = nlohmann::json::parse(testing::ReadFile(models / "models.json"));
  EXPECT_EQ(manifest["method"], "ppf");
  ASSERT_EQ(manifest["objects"].size(), 3u);
  for (int obj_id = 1; obj_id <= 3; ++obj_id)
    EXPECT_TRUE(fs::exists(models / ("obj_" + Id06(obj_id) + ".ppfmodel")));
  const fs::path csv = Dir() / "ppf.csv";
  r = RunPosebench("recognize --quiet --split train --scenes 1,3,5 --models " +
                   testing::ShellQuoted(models) + " --data " +
                   testing::ShellQuoted(Dir() / "second") + " --out " + testing::ShellQuoted(csv));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ppf models"), std::string::npos) << r.out;
  const std::vector<BopResult> rows = ReadBopResults(csv);
  for (int scene_id : {1, 3, 5}) {
    const BopResult* best = nullptr;
    for (const auto& row : rows)
      if (row.scene_id == scene_id && row.im_id == 0 && (!best || row.score > best->score))
        best = &row;
    ASSERT_NE(best, nullptr) << "no ppf detection in scene " << scene_id;
    EXPECT_EQ(best->obj_id, (scene_id - 1) / 2 + 1) << "scene " << scene_id;
  }
  for (const auto& [flag, needle] : std::vector<std::pair<std::string, std::string>>{
           {"--verify-starts 10", "--verify-starts: not a setting of ppf"},
           {"--no-verify", "--no-verify: ppf detections are always verified"},
           {"--learn", "--learn: ppf models do not learn"},
           {"--ppf-frames -2", "--ppf-frames: must be >= 1"}})
    ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(models) + " --data " +
                         testing::ShellQuoted(Dir() / "second") + " --split train " + flag +
                         " --out " + testing::ShellQuoted(Dir() / "bad_ppf.csv"),
                     needle);
  ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(Dir() / "models_mopg") +
                       " --data " + testing::ShellQuoted(Dir() / "second") +
                       " --split train --ppf-frames 2 --out " +
                       testing::ShellQuoted(Dir() / "bad_ppf.csv"),
                   "--ppf-frames: a setting of ppf models only");
  EXPECT_FALSE(fs::exists(Dir() / "bad_ppf.csv"));
}

// Seed 002 (tang): trained from the turntable views (reconstructed mesh, and exact), recognized
// frame by frame in the second dataset's sequences: the best detection of each image is its
// object, within 1 cm of the truth, in at least 90 % of the images (chance: 1 in 3); the same rows
// on 1 and 2 threads; its refused flags and a corrupt model file are one-line errors.
TEST_F(RecognizerCliTest, TangTrainsFromViewsAndRecognizesFrameByFrame) {
  const fs::path models = Dir() / "models_tang";
  CommandResult r =
      RunPosebench("train --quiet --method tang --data " + testing::ShellQuoted(Dir() / "train") +
                   " --out " + testing::ShellQuoted(models));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.out.c_str());
  const nlohmann::json manifest = nlohmann::json::parse(testing::ReadFile(models / "models.json"));
  EXPECT_EQ(manifest["method"], "tang");
  EXPECT_EQ(manifest["geometry"], "reconstructed");
  ASSERT_EQ(manifest["objects"].size(), 3u);
  for (const auto& object : manifest["objects"]) {
    EXPECT_GT(object["mesh_triangles"].get<int>(), 100) << object.dump();
    EXPECT_GT(object["features"].get<int>(), 300) << object.dump();
    EXPECT_EQ(object["hue_views"].get<int>(), 324) << object.dump();
  }
  const auto recognize = [&](const fs::path& models_dir, const std::string& extra,
                             const fs::path& csv) {
    const CommandResult result = RunPosebench(
        "recognize --quiet --single-frame --split train --scenes 1,3,5 --models " +
        testing::ShellQuoted(models_dir) + " --data " + testing::ShellQuoted(Dir() / "second") +
        " --out " + testing::ShellQuoted(csv) + extra);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    return result;
  };
  const fs::path csv = Dir() / "tang.csv";
  r = recognize(models, " --threads 2", csv);
  EXPECT_NE(r.out.find("tang models"), std::string::npos) << r.out;
  const double share = CorrectShare(csv, Dir() / "second");
  std::printf("tang, reconstructed mesh: %.3f of 72 single frames right within 1 cm\n", share);
  EXPECT_GE(share, 0.9);
  // The same rows on one thread (the time column aside).
  const fs::path one = Dir() / "tang_1.csv";
  recognize(models, " --threads 1", one);
  EXPECT_EQ(RowsWithoutTime(csv), RowsWithoutTime(one));
  // The dataset's mesh and masks instead of the reconstruction.
  const fs::path exact = Dir() / "models_tang_exact";
  r = RunPosebench("train --quiet --method tang --tang-geometry exact --data " +
                   testing::ShellQuoted(Dir() / "train") + " --out " + testing::ShellQuoted(exact));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path exact_csv = Dir() / "tang_exact.csv";
  recognize(exact, "", exact_csv);
  const double exact_share = CorrectShare(exact_csv, Dir() / "second");
  std::printf("tang, exact mesh and masks: %.3f of 72 single frames right within 1 cm\n",
              exact_share);
  EXPECT_GE(exact_share, 0.9);
  // Refused settings, each one line.
  for (const auto& [flag, needle] : std::vector<std::pair<std::string, std::string>>{
           {"--min-fit 0.5", "--min-fit: not a setting of tang"},
           {"--no-verify", "--no-verify: tang hypotheses are always verified"},
           {"--learn", "--learn: tang models do not learn"},
           {"--ppf-frames 2", "--ppf-frames: a setting of ppf models only"}})
    ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(models) + " --data " +
                         testing::ShellQuoted(Dir() / "second") + " --split train " + flag +
                         " --out " + testing::ShellQuoted(Dir() / "bad_tang.csv"),
                     needle);
  ExpectInputError("train --quiet --method mopg --tang-geometry exact --data " +
                       testing::ShellQuoted(Dir() / "train") + " --out " +
                       testing::ShellQuoted(Dir() / "bad_models"),
                   "--tang-geometry: a setting of tang models only");
  ExpectInputError("train --quiet --method tang --tang-geometry guessed --data " +
                       testing::ShellQuoted(Dir() / "train") + " --out " +
                       testing::ShellQuoted(Dir() / "bad_models"),
                   "--tang-geometry: must be reconstructed or exact, got 'guessed'");
  // A corrupt model file names itself.
  const fs::path broken = Dir() / "models_tang_broken";
  fs::create_directories(broken);
  fs::copy_file(models / "models.json", broken / "models.json");
  {
    const std::string bytes = testing::ReadFile(models / "obj_000001.tangmodel");
    std::ofstream(broken / "obj_000001.tangmodel", std::ios::binary)
        << bytes.substr(0, bytes.size() / 3);
  }
  ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(broken) + " --data " +
                       testing::ShellQuoted(Dir() / "second") + " --split train --out " +
                       testing::ShellQuoted(Dir() / "bad_tang.csv"),
                   "obj_000001.tangmodel");
  EXPECT_FALSE(fs::exists(Dir() / "bad_tang.csv"));
  EXPECT_FALSE(fs::exists(Dir() / "bad_models"));
}

// Seed 003 (liu) through the CLI with the tiny encoder: trained from the turntable's views,
// recognizing single frames of the second turntable; the same bytes on 1 and 2 threads.
TEST_F(RecognizerCliTest, LiuTrainsAnEncoderAndRecognizesFrameByFrame) {
  const auto train = [&](const fs::path& out, const std::string& extra) {
    return RunPosebench(
        "train --quiet --calibrate-scenes 0 --method liu --liu-config tiny --liu-views 24 "
        "--liu-epochs 4 --liu-train-spheres 1000 --data " +
        testing::ShellQuoted(Dir() / "train") + " --out " + testing::ShellQuoted(out) + extra);
  };
  const fs::path models = Dir() / "models_liu";
  CommandResult r = train(models, " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.out.c_str());
  const nlohmann::json manifest = nlohmann::json::parse(testing::ReadFile(models / "models.json"));
  EXPECT_EQ(manifest["method"], "liu");
  EXPECT_EQ(manifest["config"], "tiny");
  ASSERT_EQ(manifest["objects"].size(), 3u);
  EXPECT_LT(manifest["loss"]["final"].get<double>(),
            0.8 * manifest["loss"]["initial"].get<double>());
  for (const auto& object : manifest["objects"]) {
    EXPECT_EQ(object["views"].get<int>(), 24) << object.dump();
    EXPECT_GT(object["entries"].get<int>(), 24 * 100) << object.dump();
    EXPECT_GT(object["search_radius"].get<double>(), 0) << object.dump();
  }
  // Training on one thread: the same files, byte for byte.
  const fs::path one_thread = Dir() / "models_liu_1";
  ASSERT_EQ(train(one_thread, " --threads 1").exit_code, 0);
  for (const char* name :
       {"liu_encoder.pbliu", "obj_000001.liumodel", "obj_000002.liumodel", "obj_000003.liumodel"})
    EXPECT_EQ(testing::ReadFile(models / name), testing::ReadFile(one_thread / name)) << name;

  const auto recognize = [&](const std::string& extra, const fs::path& csv) {
    const CommandResult result = RunPosebench(
        "recognize --quiet --single-frame --split train --models " + testing::ShellQuoted(models) +
        " --data " + testing::ShellQuoted(Dir() / "second") + " --out " +
        testing::ShellQuoted(csv) + extra);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    return result;
  };
  const fs::path csv = Dir() / "liu.csv";
  r = recognize(" --scenes 1,3,5 --threads 2", csv);
  EXPECT_NE(r.out.find("liu models"), std::string::npos) << r.out;
  const double share = CorrectShare(csv, Dir() / "second");
  std::printf("liu, tiny encoder: %.3f of 72 single frames right within 1 cm\n", share);
  EXPECT_GE(share, 0.55);  // measured 0.611 (2026-12-22)
  // One thread: the same rows (scene 1's; the time column aside).
  const fs::path one = Dir() / "liu_1.csv";
  recognize(" --scenes 1 --threads 1", one);
  EXPECT_EQ(RowsWithoutTime(csv, 1), RowsWithoutTime(one, 1));

  // Refused settings, each one line.
  for (const auto& [flag, needle] : std::vector<std::pair<std::string, std::string>>{
           {"--no-verify", "--no-verify: liu detections are always verified"},
           {"--learn", "--learn: liu models do not learn"},
           {"--verify-starts 5", "--verify-starts: not a setting of liu"},
           {"--ppf-frames 2", "--ppf-frames: a setting of ppf models only"},
           {"--liu-sampling best", "--liu-sampling: must be fps or random, got 'best'"}})
    ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(models) + " --data " +
                         testing::ShellQuoted(Dir() / "second") + " --split train " + flag +
                         " --out " + testing::ShellQuoted(Dir() / "bad_liu.csv"),
                     needle);
  ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(Dir() / "models_mopg") +
                       " --data " + testing::ShellQuoted(Dir() / "second") +
                       " --split train --liu-keypoints 100 --out " +
                       testing::ShellQuoted(Dir() / "bad_liu.csv"),
                   "--liu-keypoints: a setting of liu models only");
  ExpectInputError("train --quiet --method mopg --liu-config tiny --data " +
                       testing::ShellQuoted(Dir() / "train") + " --out " +
                       testing::ShellQuoted(Dir() / "bad_models"),
                   "--liu-config: a setting of liu models only");
  ExpectInputError("train --quiet --method liu --liu-config huge --data " +
                       testing::ShellQuoted(Dir() / "train") + " --out " +
                       testing::ShellQuoted(Dir() / "bad_models"),
                   "--liu-config: must be tiny, default or large, got 'huge'");
  // Training without the torch module: one line naming it, nothing written.
  ::setenv("POSEBENCH_LIU_TORCH_MODULE", "/nonexistent/libposebench_liu_torch.so", 1);
  ExpectInputError("train --quiet --method liu --liu-config tiny --liu-views 2 --data " +
                       testing::ShellQuoted(Dir() / "train") + " --out " +
                       testing::ShellQuoted(Dir() / "bad_models"),
                   "/nonexistent/libposebench_liu_torch.so: cannot load the liu training module");
  ::unsetenv("POSEBENCH_LIU_TORCH_MODULE");
  // A corrupt model file and a missing encoder name themselves.
  const fs::path broken = Dir() / "models_liu_broken";
  fs::create_directories(broken);
  fs::copy_file(models / "models.json", broken / "models.json");
  {
    const std::string bytes = testing::ReadFile(models / "obj_000001.liumodel");
    std::ofstream(broken / "obj_000001.liumodel", std::ios::binary)
        << bytes.substr(0, bytes.size() / 3);
  }
  ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(broken) + " --data " +
                       testing::ShellQuoted(Dir() / "second") + " --split train --out " +
                       testing::ShellQuoted(Dir() / "bad_liu.csv"),
                   "liu_encoder.pbliu: missing");
  fs::copy_file(models / "liu_encoder.pbliu", broken / "liu_encoder.pbliu");
  ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(broken) + " --data " +
                       testing::ShellQuoted(Dir() / "second") + " --split train --out " +
                       testing::ShellQuoted(Dir() / "bad_liu.csv"),
                   "obj_000001.liumodel");
  EXPECT_FALSE(fs::exists(Dir() / "bad_liu.csv"));
  EXPECT_FALSE(fs::exists(Dir() / "bad_models"));
}

// bench ppf prints both detectors' figures on the same frames and their time ratio; no time is
// asserted, the figures are checked for their form and range only.
TEST_F(RecognizerCliTest, BenchPpfPrintsBothDetectorsAndTheirRatio) {
  const CommandResult r = RunPosebench("bench ppf --split train --frames 1 --data " +
                                       testing::ShellQuoted(Dir() / "second"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* method : {"ppf", "opencv"}) {
    std::smatch m;
    ASSERT_TRUE(std::regex_search(
        r.out, m,
        std::regex(std::string("\\n") + method +
                   R"( +recall ([0-9.]+) \((\d+) / (\d+)\)  precision ([0-9.]+))")))
        << r.out;
    EXPECT_EQ(std::stoi(m[3]), 1) << r.out;  // a turntable frame shows one object
    EXPECT_LE(std::stod(m[1]), 1.0);
  }
  EXPECT_NE(r.out.find("opencv / ppf time per frame:"), std::string::npos) << r.out;
  ExpectInputError("bench ppf --frames 0 --data " + testing::ShellQuoted(Dir() / "second"),
                   "--frames: must be >= 1");
}

// An external program as the recognizer (the BOP challenge's contract): a script that returns the
// ground truth moved by 2 mm is graded as perfect by the same evaluate, with posebench's time
// when it gives none; its bad outputs are one-line errors and leave nothing behind.
TEST_F(RecognizerCliTest, ExternalCommandIsGradedByTheSameHarness) {
  const std::string script =
      "python3 " +
      testing::ShellQuoted(testing::SourceDir() / "tests" / "external" / "gt_recognizer.py") +
      " {data} {split} {out}";
  const fs::path csv = Dir() / "external.csv";
  const std::string common = "recognize --quiet --split train --data " +
                             testing::ShellQuoted(Dir() / "second") + " --out ";
  CommandResult r = RunPosebench(common + testing::ShellQuoted(csv) + " --command " +
                                 testing::ShellQuoted(script));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("external command:"), std::string::npos) << r.out;
  const std::vector<BopResult> rows = ReadBopResults(csv);
  ASSERT_EQ(rows.size(), 6u * 24u);  // 3 objects x 2 elevations, 24 frames each
  for (const BopResult& row : rows) EXPECT_GE(row.time_s, 0);  // filled from the wall time
  r = RunPosebench("evaluate --quiet --no-vsd --split train --data " +
                   testing::ShellQuoted(Dir() / "second") + " --results " +
                   testing::ShellQuoted(csv) + " --out " +
                   testing::ShellQuoted(Dir() / "external_report"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json metrics =
      nlohmann::json::parse(testing::ReadFile(Dir() / "external_report" / "metrics.json"));
  EXPECT_DOUBLE_EQ(metrics["add_detection"]["0.1"]["recall"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(metrics["add_detection"]["0.1"]["precision"].get<double>(), 1.0);
  // The program's own time is kept.
  r = RunPosebench(common + testing::ShellQuoted(csv) + " --command " +
                   testing::ShellQuoted(script + " timed"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(ReadBopResults(csv).front().time_s, 0.25);

  const fs::path bad = Dir() / "external_bad.csv";
  for (const auto& [mode, needle] :
       std::vector<std::pair<std::string, std::string>>{{"missing", "wrote no results file"},
                                                        {"malformed", "line 146"},
                                                        {"unknown", "obj_id 999 is not in"},
                                                        {"badimage", "is not in scene"},
                                                        {"fail", "failed (exit status 3)"}})
    ExpectInputError(common + testing::ShellQuoted(bad) + " --command " +
                         testing::ShellQuoted(script + " " + mode),
                     needle);
  EXPECT_FALSE(fs::exists(bad));
  ExpectInputError(common + testing::ShellQuoted(bad) + " --command true --models " +
                       testing::ShellQuoted(Dir() / "models_mopg"),
                   "give one of them");
  // No leftovers of the command's folder beside --out.
  for (const auto& entry : fs::directory_iterator(Dir()))
    EXPECT_EQ(entry.path().filename().string().find(".posebench_external_"), std::string::npos)
        << entry.path();
}

// The benchmark prints both model sets' times and their ratio; it asserts no time.
TEST_F(RecognizerCliTest, BenchRecognizePrintsBothSetsAndTheirRatio) {
  CommandResult r = RunPosebench("bench recognize --split train --subset 1 --repeats 1 --models " +
                                 testing::ShellQuoted(Dir() / "models_mopg") + " --data " +
                                 testing::ShellQuoted(Dir() / "second"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("6 scene models"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("verified against the depth"), std::string::npos) << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(against all 3 models: [0-9.]+ ms per call)")))
      << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"([0-9.]+ ms verification CPU)"))) << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(baseline, the first 1 models: [0-9.]+ ms)")))
      << r.out;
  EXPECT_TRUE(
      std::regex_search(r.out, std::regex(R"(ratio all/baseline: [0-9.]+ in time for 3\.00)")))
      << r.out;
  r = RunPosebench("bench recognize --subset 0 --models " +
                   testing::ShellQuoted(Dir() / "models_mopg") + " --data " +
                   testing::ShellQuoted(Dir() / "second"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--subset"), std::string::npos) << r.err;
}

TEST_F(RecognizerCliTest, BadInputsAreOneLineErrors) {
  TempDir dir;
  // A models folder with no models.
  fs::create_directories(dir / "empty");
  ExpectInputError("recognize --models " + testing::ShellQuoted(dir / "empty") + " --data " +
                       testing::ShellQuoted(Dir() / "second") + " --out " +
                       testing::ShellQuoted(dir / "r.csv"),
                   "models.json: missing");
  // A vocabulary whose descriptor size does not match SIFT's.
  cv::Mat words(8, 64, CV_32F);
  cv::randu(words, 0, 1);
  recognizer::Vocabulary(words, "64-d test words").Save(dir / "v64.pbvocab");
  ExpectInputError("train --calibrate-scenes 0 --quiet --data " +
                       testing::ShellQuoted(Dir() / "train") + " --vocabulary " +
                       testing::ShellQuoted(dir / "v64.pbvocab") + " --out " +
                       testing::ShellQuoted(dir / "m64"),
                   "64");
  // A corrupt vocabulary file.
  testing::WriteFile(dir / "bad.pbvocab", "posebench\0garbage");
  ExpectInputError("train --calibrate-scenes 0 --quiet --data " +
                       testing::ShellQuoted(Dir() / "train") + " --vocabulary " +
                       testing::ShellQuoted(dir / "bad.pbvocab") + " --out " +
                       testing::ShellQuoted(dir / "mbad"),
                   "bad.pbvocab");
  // Presets and verification settings out of range.
  ExpectInputError("train --calibrate-scenes 0 --data " + testing::ShellQuoted(Dir() / "train") +
                       " --preset fancy --out " + testing::ShellQuoted(dir / "mp"),
                   "--preset: must be default or paper");
  EXPECT_FALSE(fs::exists(dir / "mp"));
  for (const auto& [flag, needle] : std::vector<std::pair<std::string, std::string>>{
           {"--min-fit 0", "--min-fit: must be in (0, 1]"},
           {"--min-fit 1.5", "--min-fit: must be in (0, 1]"},
           {"--verify-starts -3", "--verify-starts: must be >= 0"},
           {"--min-mode-score -0.5", "--min-mode-score: must be >= 0"},
           {"--preset fancy", "--preset: must be default or paper"}})
    ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(Dir() / "models_mopg") +
                         " --data " + testing::ShellQuoted(Dir() / "second") + " --split train " +
                         flag + " --out " + testing::ShellQuoted(dir / "bad_flags.csv"),
                     needle);
  EXPECT_FALSE(fs::exists(dir / "bad_flags.csv"));
  // Unknown method, and a non-empty output folder.
  ExpectInputError("train --calibrate-scenes 0 --data " + testing::ShellQuoted(Dir() / "train") +
                       " --method sift --out " + testing::ShellQuoted(dir / "m"),
                   "--method");
  ExpectInputError("train --calibrate-scenes 0 --data " + testing::ShellQuoted(Dir() / "train") +
                       " --out " + testing::ShellQuoted(Dir() / "models_mopg"),
                   "not empty");
  // A dataset without depth: copy one scene's JSONs and color only.
  const fs::path nodepth = dir / "nodepth";
  fs::create_directories(nodepth / "test" / "000000");
  fs::copy(Dir() / "second" / "models", nodepth / "models", fs::copy_options::recursive);
  fs::copy(Dir() / "second" / "camera.json", nodepth / "camera.json");
  for (const char* f : {"scene_camera.json", "scene_gt.json", "scene_gt_info.json"})
    fs::copy(Dir() / "second" / "train" / "000001" / f, nodepth / "test" / "000000" / f);
  fs::copy(Dir() / "second" / "train" / "000001" / "rgb", nodepth / "test" / "000000" / "rgb",
           fs::copy_options::recursive);
  ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(Dir() / "models_mopg") +
                       " --data " + testing::ShellQuoted(nodepth) + " --out " +
                       testing::ShellQuoted(dir / "r.csv"),
                   "depth");
  EXPECT_FALSE(fs::exists(dir / "r.csv")) << "a failed run left a results file";
  // Frames without camera poses: an error naming scene_camera.json, unless --single-frame.
  fs::copy(Dir() / "second" / "train" / "000001" / "depth", nodepth / "test" / "000000" / "depth",
           fs::copy_options::recursive);
  nlohmann::json cameras =
      nlohmann::json::parse(testing::ReadFile(nodepth / "test" / "000000" / "scene_camera.json"));
  for (auto& [key, camera] : cameras.items()) {
    camera.erase("cam_R_w2c");
    camera.erase("cam_t_w2c");
  }
  testing::WriteFile(nodepth / "test" / "000000" / "scene_camera.json", cameras.dump());
  ExpectInputError("recognize --quiet --models " + testing::ShellQuoted(Dir() / "models_mopg") +
                       " --data " + testing::ShellQuoted(nodepth) + " --out " +
                       testing::ShellQuoted(dir / "r.csv"),
                   "camera pose");
  const CommandResult r = RunPosebench(
      "recognize --quiet --single-frame --models " + testing::ShellQuoted(Dir() / "models_mopg") +
      " --data " + testing::ShellQuoted(nodepth) + " --out " + testing::ShellQuoted(dir / "r.csv"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "r.csv"));
}

// --use-noisy-poses trains from posebench.json's perturbed trajectory: it runs, and the models
// differ from those of the exact poses (the poses really are taken from there).
TEST(RecognizerNoisyPosesTest, TrainsFromThePerturbedTrajectory) {
  TempDir dir;
  CommandResult r =
      RunPosebench("turntable --quiet --mesh " +
                   testing::ShellQuoted(testing::SourceDir() / "meshes" / "obj_01_box.glb") +
                   " --frames-per-rev 12 --elevations 45 --pose-noise-trans-m 0.02 "
                   "--pose-noise-rot-deg 2 --out " +
                   testing::ShellQuoted(dir / "noisy"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* variant : {"exact", "perturbed"}) {
    const std::string flag = std::string(variant) == "perturbed" ? " --use-noisy-poses" : "";
    r = RunPosebench("train --calibrate-scenes 0 --quiet --data " +
                     testing::ShellQuoted(dir / "noisy") + flag + " --out " +
                     testing::ShellQuoted(dir / variant));
    ASSERT_EQ(r.exit_code, 0) << variant << ": " << r.err;
  }
  EXPECT_NE(testing::ReadFile(dir / "exact" / "obj_000001.pbmodel"),
            testing::ReadFile(dir / "perturbed" / "obj_000001.pbmodel"));
  // compare-models builds its evaluation models from the perturbed trajectory alike: the object
  // is still recognized, and the pose errors differ from those of the exact poses.
  std::map<std::string, nlohmann::json> figures;
  for (const char* variant : {"exact", "perturbed"}) {
    const std::string flag = std::string(variant) == "perturbed" ? " --use-noisy-poses" : "";
    const fs::path json = dir / (std::string("compare_") + variant + ".json");
    r = RunPosebench("compare-models --quiet --every 3 --models " +
                     testing::ShellQuoted(dir / "exact") + " --data " +
                     testing::ShellQuoted(dir / "noisy") + flag + " --json " +
                     testing::ShellQuoted(json));
    ASSERT_EQ(r.exit_code, 0) << variant << ": " << r.err;
    figures[variant] = nlohmann::json::parse(testing::ReadFile(json));
  }
  EXPECT_EQ(figures["perturbed"]["noisy_poses"], true);
  EXPECT_EQ(figures["exact"]["noisy_poses"], false);
  EXPECT_GT(figures["perturbed"]["correct"].get<int>(), 0);
  EXPECT_NE(figures["perturbed"]["per_trial"][0]["translation_error_m"],
            figures["exact"]["per_trial"][0]["translation_error_m"]);
  // A dataset without a perturbed trajectory (not ours) is a clear error.
  fs::create_directories(dir / "copy");
  fs::copy(dir / "noisy", dir / "copy", fs::copy_options::recursive);
  fs::remove(dir / "copy" / "posebench.json");
  ExpectInputError("train --calibrate-scenes 0 --quiet --use-noisy-poses --data " +
                       testing::ShellQuoted(dir / "copy") + " --out " +
                       testing::ShellQuoted(dir / "m"),
                   "posebench.json");
  ExpectInputError("compare-models --quiet --use-noisy-poses --models " +
                       testing::ShellQuoted(dir / "exact") + " --data " +
                       testing::ShellQuoted(dir / "copy"),
                   "posebench.json");
}

}  // namespace
}  // namespace posebench
