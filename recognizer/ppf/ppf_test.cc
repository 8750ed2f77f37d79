// The point-pair-feature recognizer on depth ray-cast analytically from boxes on a table, lying
// in random poses about the vertical (no sim/: recognizer tests may not use the renderer).
#include "recognizer/ppf/ppf.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "core/error.h"
#include "recognizer/verify/box_scene_test_util.h"
#include "tests/support/test_support.h"

namespace posebench::recognizer {
namespace {

// The largest distance from a model surface point under `estimate` to the nearest one under
// `truth`, over a few hundred points: 0 for the right pose or a symmetry of the box.
double SymmetricError(const SurfaceSample& surface, const Pose& estimate, const Pose& truth) {
  double worst = 0;
  const std::size_t stride = std::max<std::size_t>(1, surface.size() / 300);
  for (std::size_t i = 0; i < surface.size(); i += stride) {
    const Eigen::Vector3d p = estimate * surface.points_in_model[i].cast<double>();
    double best = 1e9;
    for (std::size_t j = 0; j < surface.size(); ++j)
      best = std::min(best, (truth * surface.points_in_model[j].cast<double>() - p).norm());
    worst = std::max(worst, best);
  }
  return worst;
}

class PpfTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Two boxes of different proportions (a flat one and a tall one), both resting on a face.
    models_.push_back(TrainPpfModel(1, "flat", BoxMesh({0.20f, 0.14f, 0.05f}), options_));
    models_.push_back(TrainPpfModel(2, "tall", BoxMesh({0.07f, 0.07f, 0.18f}), options_));
    std::mt19937 random(7);
    std::uniform_real_distribution<double> yaw(-3.1, 3.1);
    truth_.push_back(Pose(So3Exp(Eigen::Vector3d(0, 0, yaw(random))), {-0.12, 0.02, 0.025}));
    truth_.push_back(Pose(So3Exp(Eigen::Vector3d(0, 0, yaw(random))), {0.12, -0.03, 0.09}));
    world_.boxes.push_back({truth_[0], {0.20, 0.14, 0.05}});
    world_.boxes.push_back({truth_[1], {0.07, 0.07, 0.18}});
    for (double azimuth : {20.0, 140.0, 260.0})
      views_.push_back(RenderBoxes(world_, LookAt({0, 0, 0.05}, azimuth, 45, 1.0)));
  }
  PpfOptions options_;
  std::vector<PpfModel> models_;
  std::vector<Pose> truth_;
  BoxWorld world_;
  std::vector<DepthView> views_;
};

TEST_F(PpfTest, ModelSampleIsAtTauOfTheDiameter) {
  const PpfModel& flat = models_[0];
  const double diameter = std::sqrt(0.2 * 0.2 + 0.14 * 0.14 + 0.05 * 0.05);
  EXPECT_NEAR(flat.diameter_m, diameter, 1e-5);
  EXPECT_NEAR(flat.sampling_m, 0.05 * diameter, 1e-7);
  EXPECT_NEAR(flat.extent_m, 0.2, 1e-6);
  // Surface 2 (20x14 + 20x5 + 14x5) cm^2 = 900 cm^2 at (1.24 cm)^2 voxels: a few hundred points.
  EXPECT_GT(flat.sample.size(), 300u);
  EXPECT_LT(flat.sample.size(), 1200u);
  EXPECT_GT(flat.surface.size(), flat.sample.size());  // the verification's is finer
}

TEST_F(PpfTest, FindsBothBoxesInASingleFrame) {
  const PpfRecognizer recognizer(models_, options_);
  const std::vector<DepthView> one{views_[0]};
  PpfStats stats;
  const std::vector<Detection> detections = recognizer.Recognize(one, &stats);
  EXPECT_GT(stats.pairs, 0);
  EXPECT_GT(stats.votes, 0);
  for (int obj_id : {1, 2}) {
    const auto it = std::find_if(detections.begin(), detections.end(),
                                 [&](const Detection& d) { return d.obj_id == obj_id; });
    ASSERT_NE(it, detections.end()) << "obj " << obj_id << " not found";
    const PpfModel& model = models_[std::size_t(obj_id - 1)];
    EXPECT_LT(SymmetricError(model.surface, it->world_from_model, truth_[std::size_t(obj_id - 1)]),
              0.1 * model.diameter_m)
        << "obj " << obj_id;
    EXPECT_GT(it->score, 0.7);
    EXPECT_TRUE(it->verified);
  }
  // At most one detection per box: nothing else in the scene explains depth.
  EXPECT_LE(detections.size(), 2u);
}

TEST_F(PpfTest, FusedViewsGiveWorldPosesAndTheSameOnAnyThreadCount) {
  PpfOptions one_thread = options_;
  one_thread.threads = 1;
  PpfOptions two_threads = options_;
  two_threads.threads = 2;
  const std::vector<Detection> a = PpfRecognizer(models_, one_thread).Recognize(views_);
  const std::vector<Detection> b = PpfRecognizer(models_, two_threads).Recognize(views_);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].obj_id, b[i].obj_id);
    EXPECT_EQ(a[i].score, b[i].score);
    EXPECT_EQ(a[i].world_from_model.translation(), b[i].world_from_model.translation());
  }
  for (int obj_id : {1, 2}) {
    const auto it =
        std::find_if(a.begin(), a.end(), [&](const Detection& d) { return d.obj_id == obj_id; });
    ASSERT_NE(it, a.end()) << "obj " << obj_id << " not found in the fused views";
    const PpfModel& model = models_[std::size_t(obj_id - 1)];
    EXPECT_LT(SymmetricError(model.surface, it->world_from_model, truth_[std::size_t(obj_id - 1)]),
              0.05 * model.diameter_m);
  }
}

TEST_F(PpfTest, AnEmptyTableGivesNothing) {
  BoxWorld empty;
  const std::vector<DepthView> views{RenderBoxes(empty, LookAt({0, 0, 0}, 30, 45, 1.0))};
  EXPECT_TRUE(PpfRecognizer(models_, options_).Recognize(views).empty());
  EXPECT_TRUE(PpfRecognizer(models_, options_).Recognize({}).empty());
}

TEST_F(PpfTest, ModelFileRoundTripsAndBadFilesAreNamed) {
  const testing::TempDir dir;
  const std::filesystem::path path = PpfModelPath(dir.path(), 1);
  SavePpfModel(models_[0], path);
  const PpfModel loaded = LoadPpfModel(path);
  EXPECT_EQ(loaded.obj_id, 1);
  EXPECT_EQ(loaded.name, "flat");
  EXPECT_EQ(loaded.sampling_m, models_[0].sampling_m);
  ASSERT_EQ(loaded.sample.size(), models_[0].sample.size());
  EXPECT_EQ(loaded.sample.points_in_model[3], models_[0].sample.points_in_model[3]);
  EXPECT_EQ(LoadPpfModels(dir.path()).size(), 1u);

  // Truncated: one clear error naming the file.
  const std::uintmax_t size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  try {
    LoadPpfModel(path);
    FAIL() << "a truncated model loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.filename().string()), std::string::npos) << e.what();
  }
  const testing::TempDir empty;
  EXPECT_THROW(LoadPpfModels(empty.path()), InputError);
}

TEST(PpfOptionsTest, BadSettingsAreErrors) {
  PpfOptions o;
  o.angle_bins = 31;
  EXPECT_THROW(o.Check(), InputError);
  o = PpfOptions();
  o.frames = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = PpfOptions();
  o.sampling_fraction = 0.5;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace posebench::recognizer
