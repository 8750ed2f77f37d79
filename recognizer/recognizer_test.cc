// The recognizer on synthetic keypoints: the whole chain after the image front end (models,
// scene model, cross-correlation, modes, thresholds, files), with known answers.
#include "recognizer/recognizer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <fstream>
#include <numbers>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/random.h"
#include "tests/support/test_support.h"

namespace posebench::recognizer {
namespace {

using ::posebench::testing::PosesNear;
using ::posebench::testing::TempDir;
using ::posebench::testing::TestRng;

constexpr int kWords = 30;
constexpr double kDeg = std::numbers::pi / 180.0;

// An object: keypoints at fixed poses on it (model frame), each with a word.
struct SyntheticObject {
  std::vector<Pose> model_from_keypoint;
  std::vector<int> words;
};

SyntheticObject MakeObject(std::mt19937_64& rng, int keypoints) {
  SyntheticObject object;
  for (int i = 0; i < keypoints; ++i) {
    const Eigen::Vector3d position(UniformIn(rng, -0.05, 0.05), UniformIn(rng, -0.05, 0.05),
                                   UniformIn(rng, -0.08, 0.08));
    object.model_from_keypoint.emplace_back(RandomRotation(rng), position);
    object.words.push_back(int(rng() % kWords));
  }
  return object;
}

// What a camera at cam_from_model sees: every keypoint, with noise of the given size.
FrameWords ViewOf(const SyntheticObject& object, const Pose& cam_from_model, std::mt19937_64& rng,
                  double noise_m = 0.001, double noise_rad = 1 * kDeg) {
  FrameWords view;
  for (std::size_t i = 0; i < object.model_from_keypoint.size(); ++i) {
    Vector6d eta;
    for (int a = 0; a < 3; ++a) eta(a) = noise_m * StandardNormal(rng);
    for (int a = 3; a < 6; ++a) eta(a) = noise_rad * StandardNormal(rng);
    Keypoint6D keypoint;
    keypoint.cam_from_keypoint = cam_from_model * object.model_from_keypoint[i] * Pose::Exp(eta);
    keypoint.covariance_in_keypoint = Matrix6d::Zero();
    keypoint.covariance_in_keypoint.diagonal() << 4e-6, 4e-6, 4e-6, std::pow(3 * kDeg, 2),
        std::pow(3 * kDeg, 2), std::pow(3 * kDeg, 2);
    view.features.keypoints.push_back(keypoint);
    view.words.push_back(object.words[i]);
  }
  return view;
}

FrameWords Concatenate(const FrameWords& a, const FrameWords& b) {
  FrameWords out = a;
  out.features.keypoints.insert(out.features.keypoints.end(), b.features.keypoints.begin(),
                                b.features.keypoints.end());
  out.words.insert(out.words.end(), b.words.begin(), b.words.end());
  return out;
}

Vocabulary TestVocabulary() {
  cv::Mat words(kWords, 128, CV_32F);
  cv::randu(words, 0, 1);
  return Vocabulary(words, "test words");
}

Pose CameraLookingAtObject(std::mt19937_64& rng) {
  // The object ~0.8 m in front of the camera, any orientation.
  return Pose(RandomRotation(rng),
              Eigen::Vector3d(UniformIn(rng, -0.1, 0.1), UniformIn(rng, -0.1, 0.1), 0.8));
}

class RecognizerTest : public ::testing::TestWithParam<MixtureKind> {
 protected:
  void SetUp() override {
    options_.kind = GetParam();
    options_.threads = 2;
    std::mt19937_64 rng = TestRng(1);
    objects_ = {MakeObject(rng, 150), MakeObject(rng, 150)};
    std::vector<CalibrationScene> calibration;
    for (int o = 0; o < 2; ++o) {
      ObjectModelBuilder builder(o + 1, "object" + std::to_string(o + 1), vocabulary_, options_);
      for (int v = 0; v < 12; ++v) {
        const Pose cam_from_model = CameraLookingAtObject(rng);
        builder.AddView(ViewOf(objects_[o], cam_from_model, rng), cam_from_model, {}, {},
                        CameraIntrinsics::KinectV1());
      }
      models_.push_back(builder.Finish());
      for (int v = 0; v < 4; ++v) {
        const Pose cam_from_model = CameraLookingAtObject(rng);
        calibration.push_back({o, {ViewOf(objects_[o], cam_from_model, rng)}, {cam_from_model}});
      }
    }
    calibration_ = CalibrateThresholds(&models_, calibration, options_);
  }

  RecognizerOptions options_;
  Vocabulary vocabulary_ = TestVocabulary();
  std::vector<SyntheticObject> objects_;
  std::vector<ObjectModel> models_;
  CalibrationSummary calibration_;
};

// The threshold rule: the geometric mean of the two quantiles while they separate, the best
// Youden J within them once they overlap, and no jump in between.
TEST(ThresholdFromScoresTest, SeparatedOverlappingAndContinuousBetween) {
  std::vector<double> falses;
  for (int i = 0; i < 600; ++i) falses.push_back(1000.0 + 100.0 * std::sin(0.37 * i));  // <= 1100
  std::vector<double> trues;
  for (int i = 0; i < 60; ++i) trues.push_back(2000.0 + 20.0 * i);
  const double q10 = 2000.0 + 20.0 * 5.9;  // interpolated 10 % quantile of trues
  double q99 = 0;
  {
    std::vector<double> sorted = falses;
    std::sort(sorted.begin(), sorted.end());
    const double position = 0.99 * 599;
    const auto low = std::size_t(position);
    q99 = sorted[low] + (position - double(low)) * (sorted[low + 1] - sorted[low]);
  }
  EXPECT_NEAR(ThresholdFromScores(trues, falses), std::sqrt(q10 * q99), 1e-9 * q10);

  // Shift the true scores down through the boundary (q10 crosses q99 at a shift of about 1018):
  // kappa moves continuously, and once they overlap it stays between the two quantiles.
  double previous = -1;
  for (double shift = 950; shift <= 1040; shift += 2) {
    std::vector<double> shifted = trues;
    for (double& v : shifted) v -= shift;
    const double kappa = ThresholdFromScores(shifted, falses);
    if (previous > 0) {
      EXPECT_LT(std::abs(kappa - previous), 0.03 * previous) << shift;
    }
    previous = kappa;
  }
  std::vector<double> overlapping = trues;
  for (double& v : overlapping) v -= 1100;  // q10 at 1018, below the false scores' q99
  const double kappa = ThresholdFromScores(overlapping, falses);
  EXPECT_GE(kappa, q10 - 1100) << "below the true scores' 10 % quantile";
  EXPECT_LE(kappa, q99) << "above the false scores' 99 % quantile";

  EXPECT_EQ(ThresholdFromScores({}, {}), 0);
  EXPECT_DOUBLE_EQ(ThresholdFromScores({}, falses),
                   *std::max_element(falses.begin(), falses.end()));
  EXPECT_DOUBLE_EQ(ThresholdFromScores(trues, {}), 0.5 * q10);
}

TEST_P(RecognizerTest, CalibrationSeparatesTrueAndFalseScores) {
  EXPECT_GT(calibration_.kappa, 0);
  EXPECT_EQ(calibration_.true_scores, 8);
  EXPECT_GT(calibration_.true_q10, calibration_.false_q99);
  EXPECT_EQ(calibration_.train_true_positive_rate, 1.0);
  EXPECT_EQ(calibration_.train_false_positive_rate, 0.0);
  for (const ObjectModel& model : models_) EXPECT_GT(model.alpha, 0);
}

TEST_P(RecognizerTest, OneViewMovedByAKnownTransformGivesItBack) {
  std::mt19937_64 rng = TestRng(2);
  const Recognizer recognizer(models_, options_);
  for (int trial = 0; trial < 3; ++trial) {
    const Pose cam_from_model = CameraLookingAtObject(rng);
    const Pose world_from_cam(RandomRotation(rng), Eigen::Vector3d(0.3, -0.2, 1.0));
    SceneModel scene(options_.kind, kWords, options_);
    scene.AddFrame(ViewOf(objects_[0], cam_from_model, rng), world_from_cam);
    const std::vector<Detection> detections = recognizer.Recognize(scene);
    ASSERT_FALSE(detections.empty());
    EXPECT_EQ(detections.front().obj_id, 1);
    EXPECT_TRUE(PosesNear(detections.front().world_from_model, world_from_cam * cam_from_model,
                          2 * kDeg, 0.003));
    for (const Detection& d : detections) EXPECT_NE(d.obj_id, 2) << "the distractor was detected";
  }
}

TEST_P(RecognizerTest, TwoCopiesGiveTwoDetections) {
  std::mt19937_64 rng = TestRng(3);
  const Recognizer recognizer(models_, options_);
  const Pose cam_from_a = CameraLookingAtObject(rng);
  const Pose cam_from_b = Pose(RandomRotation(rng), Eigen::Vector3d(0.35, 0.05, 1.0));
  SceneModel scene(options_.kind, kWords, options_);
  scene.AddFrame(
      Concatenate(ViewOf(objects_[0], cam_from_a, rng), ViewOf(objects_[0], cam_from_b, rng)),
      Pose::Identity());
  std::vector<Detection> detections = recognizer.Recognize(scene);
  std::erase_if(detections, [](const Detection& d) { return d.obj_id != 1; });
  ASSERT_EQ(detections.size(), 2u);
  const bool a_first = detections[0].world_from_model.TranslationDistanceTo(cam_from_a) < 0.05;
  EXPECT_TRUE(PosesNear(detections[a_first ? 0 : 1].world_from_model, cam_from_a, 2 * kDeg, 0.003));
  EXPECT_TRUE(PosesNear(detections[a_first ? 1 : 0].world_from_model, cam_from_b, 2 * kDeg, 0.003));
}

TEST_P(RecognizerTest, AbsentObjectIsNotDetected) {
  std::mt19937_64 rng = TestRng(4);
  const Recognizer recognizer(models_, options_);
  SceneModel scene(options_.kind, kWords, options_);
  scene.AddFrame(ViewOf(objects_[1], CameraLookingAtObject(rng), rng), Pose::Identity());
  const std::vector<Detection> detections = recognizer.Recognize(scene);
  ASSERT_FALSE(detections.empty());
  for (const Detection& d : detections) EXPECT_EQ(d.obj_id, 2);
}

TEST_P(RecognizerTest, EmptySceneAndEmptyModelGiveNothing) {
  const Recognizer recognizer(models_, options_);
  SceneModel scene(options_.kind, kWords, options_);
  EXPECT_TRUE(recognizer.Recognize(scene).empty());
  scene.AddFrame(FrameWords{}, Pose::Identity());  // a frame without keypoints
  EXPECT_TRUE(recognizer.Recognize(scene).empty());
  ObjectModelBuilder builder(9, "empty", vocabulary_, options_);
  const ObjectModel empty = builder.Finish();
  EXPECT_EQ(empty.ComponentCount(), 0);
  EXPECT_TRUE(recognizer.Correlate(empty, scene).empty());
}

TEST_P(RecognizerTest, ModelFilesRoundTripAndRefuseDamage) {
  TempDir dir;
  const auto path = ObjectModelPath(dir.path(), 1);
  SaveObjectModel(models_[0], path);
  EXPECT_EQ(models_[0].FileBytes(), std::filesystem::file_size(path));
  const ObjectModel loaded = LoadObjectModel(path);
  EXPECT_EQ(loaded.obj_id, 1);
  EXPECT_EQ(loaded.kind, models_[0].kind);
  EXPECT_EQ(loaded.alpha, models_[0].alpha);
  ASSERT_EQ(loaded.ComponentCount(), models_[0].ComponentCount());
  for (std::size_t w = 0; w < loaded.words.size(); ++w)
    for (std::size_t c = 0; c < loaded.words[w].components().size(); ++c) {
      const PoseGaussian& a = loaded.words[w].components()[c];
      const PoseGaussian& b = models_[0].words[w].components()[c];
      EXPECT_EQ(a.weight, b.weight);
      EXPECT_TRUE(PosesNear(a.mean, b.mean, 1e-9, 1e-12));
      EXPECT_NEAR((a.covariance - b.covariance).norm(), 0, 1e-6 * b.covariance.norm());
    }
  // A flipped byte in the middle is a corrupt file, not a crash.
  std::string bytes = ::posebench::testing::ReadFile(path);
  bytes[bytes.size() / 2] ^= 0x5a;
  ::posebench::testing::WriteFile(path, bytes);
  EXPECT_THROW(LoadObjectModel(path), InputError);
  // A vocabulary file is not a model.
  vocabulary_.Save(dir / "v.pbvocab");
  EXPECT_THROW(LoadObjectModel(dir / "v.pbvocab"), InputError);
}

TEST_P(RecognizerTest, SurfaceRoundTripsAndSizeLimitDropsTheFewestVotes) {
  TempDir dir;
  ObjectModel model = models_[0];
  model.training_poses = 3;
  for (int i = 0; i < 50; ++i) {
    model.surface.points_in_model.emplace_back(0.001f * float(i), 0.02f, -0.01f);
    model.surface.normals_in_model.push_back(Eigen::Vector3f(1, float(i), 2).normalized());
    model.surface.colors_bgr.emplace_back(i, 2 * i, 255 - i);
  }
  model.surface.spacing_m = 0.005;
  const auto path = ObjectModelPath(dir.path(), 1);
  SaveObjectModel(model, path);
  EXPECT_EQ(model.FileBytes(), std::filesystem::file_size(path));
  const ObjectModel loaded = LoadObjectModel(path);
  EXPECT_EQ(loaded.training_poses, 3);
  EXPECT_EQ(loaded.surface.spacing_m, 0.005);
  ASSERT_EQ(loaded.surface.size(), 50u);
  for (std::size_t i = 0; i < 50; ++i) {
    EXPECT_EQ(loaded.surface.points_in_model[i], model.surface.points_in_model[i]);
    EXPECT_EQ(loaded.surface.normals_in_model[i], model.surface.normals_in_model[i]);
    EXPECT_EQ(loaded.surface.colors_bgr[i], model.surface.colors_bgr[i]);
  }

  ObjectModel limited = model;
  EXPECT_EQ(LimitModelBytes(&limited, 0), 0);
  EXPECT_EQ(LimitModelBytes(&limited, model.FileBytes()), 0);
  const std::size_t budget = model.FileBytes() / 2;
  const int dropped = LimitModelBytes(&limited, budget);
  EXPECT_GT(dropped, 0);
  EXPECT_LE(limited.FileBytes(), budget);
  EXPECT_EQ(limited.ComponentCount(), model.ComponentCount() - dropped);
  double lightest_kept = 1e300;
  for (const PoseMixture& mixture : limited.words)
    for (const PoseGaussian& g : mixture.components())
      lightest_kept = std::min(lightest_kept, g.weight);
  // Every dropped component weighed at most the lightest kept one.
  std::vector<double> all;
  for (const PoseMixture& mixture : model.words)
    for (const PoseGaussian& g : mixture.components()) all.push_back(g.weight);
  std::sort(all.begin(), all.end());
  EXPECT_LE(all[std::size_t(dropped) - 1], lightest_kept);
}

TEST_P(RecognizerTest, ModelSetsAreChecked) {
  TempDir dir;
  EXPECT_THROW(LoadModelSet(dir.path()), InputError);  // no models
  EXPECT_THROW(LoadModelSet(dir / "absent"), InputError);
  SaveObjectModel(models_[0], ObjectModelPath(dir.path(), 1));
  EXPECT_THROW(LoadModelSet(dir.path()), InputError);   // no vocabulary
  TestVocabulary().Save(VocabularyPathIn(dir.path()));  // another vocabulary
  EXPECT_THROW(LoadModelSet(dir.path()), InputError);
  vocabulary_.Save(VocabularyPathIn(dir.path()));
  const ModelSet set = LoadModelSet(dir.path());
  ASSERT_EQ(set.models.size(), 1u);
  EXPECT_EQ(set.models[0].obj_id, 1);
  // A model trained with another front end is named, beside the first one (the message named
  // neither file once; found by the fuzz test).
  ObjectModel other = models_[0];
  other.obj_id = 2;
  other.sift_contrast_threshold *= 2;
  SaveObjectModel(other, ObjectModelPath(dir.path(), 2));
  const std::string error = testing::InputErrorOf([&] { LoadModelSet(dir.path()); });
  EXPECT_TRUE(testing::Contains(
      error, ObjectModelPath(dir.path(), 2).string() + ": trained with other settings"))
      << error;
}

// The words beyond the vocabulary's tell the folder which extra features its models vote with
// (the global features' 400, the shape keypoints' 128, both, or neither), and recognition follows.
TEST_P(RecognizerTest, ExtraWordsOfAModelSetSayWhichFeaturesItUses) {
  for (const auto& [global, shape] :
       {std::pair(false, true), std::pair(true, true), std::pair(true, false)}) {
    RecognizerOptions options = options_;
    options.global_features = global;
    options.shape_keypoints = shape;
    ObjectModelBuilder builder(1, "object1", vocabulary_, options);
    std::mt19937_64 rng = TestRng(7);
    const Pose cam_from_model = CameraLookingAtObject(rng);
    builder.AddView(ViewOf(objects_[0], cam_from_model, rng), cam_from_model, {}, {},
                    CameraIntrinsics::KinectV1());
    ObjectModel model = builder.Finish();
    model.alpha = 1;
    EXPECT_EQ(int(model.words.size()), WordCount(vocabulary_, options));
    TempDir dir;
    vocabulary_.Save(VocabularyPathIn(dir.path()));
    SaveObjectModel(model, ObjectModelPath(dir.path(), 1));
    const ModelSet set = LoadModelSet(dir.path());
    ASSERT_EQ(set.models.size(), 1u);
    EXPECT_EQ(set.models[0].global_words, global ? GlobalFeatureOptions().Words() : 0);
    EXPECT_EQ(set.models[0].shape_words, shape ? ShapeKeypointOptions().Words() : 0);
    const RecognizerOptions applied = ApplyModelSettings(set.models, RecognizerOptions());
    EXPECT_EQ(applied.global_features, global);
    EXPECT_EQ(applied.shape_keypoints, shape);
    // One model of each kind in a folder: refused, naming the file.
    ObjectModel plain = models_[0];
    plain.obj_id = 2;
    SaveObjectModel(plain, ObjectModelPath(dir.path(), 2));
    EXPECT_THROW(LoadModelSet(dir.path()), InputError);
  }
}

TEST_P(RecognizerTest, SameInputSameOutputOnAnyThreadCount) {
  std::mt19937_64 rng = TestRng(5);
  SceneModel scene(options_.kind, kWords, options_);
  scene.AddFrame(Concatenate(ViewOf(objects_[0], CameraLookingAtObject(rng), rng),
                             ViewOf(objects_[1], Pose(RandomRotation(rng), {0.4, 0, 1}), rng)),
                 Pose::Identity());
  RecognizerOptions one = options_;
  one.threads = 1;
  const std::vector<Detection> a = Recognizer(models_, one).Recognize(scene);
  const std::vector<Detection> b = Recognizer(models_, options_).Recognize(scene);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].obj_id, b[i].obj_id);
    EXPECT_EQ(a[i].score, b[i].score);
    EXPECT_EQ(a[i].world_from_model.ToMatrix(), b[i].world_from_model.ToMatrix());
  }
}

// Incremental learning: an object trained on one side only is found by that side in a scene that
// shows both; learning from that detection teaches the model the other side, which is then found
// alone. Keypoints the detection's verification did not confirm (another object's) are not learned.
TEST_P(RecognizerTest, LearningFromADetectionTeachesTheUnseenSide) {
  std::mt19937_64 rng = TestRng(6);
  SyntheticObject trained_side = MakeObject(rng, 150), other_side = MakeObject(rng, 150);
  ObjectModelBuilder builder(3, "two-sided", vocabulary_, options_);
  for (int v = 0; v < 12; ++v) {
    const Pose cam_from_model = CameraLookingAtObject(rng);
    builder.AddView(ViewOf(trained_side, cam_from_model, rng), cam_from_model, {}, {},
                    CameraIntrinsics::KinectV1());
  }
  ObjectModel model = builder.Finish();
  model.alpha = models_[0].alpha / models_[0].ComponentCount() * model.ComponentCount();
  // Its surface: where the keypoints of both sides lie (learning keeps the keypoints on it).
  model.surface.spacing_m = 0.005;
  for (const SyntheticObject* side : {&trained_side, &other_side})
    for (const Pose& k : side->model_from_keypoint)
      model.surface.points_in_model.push_back(k.translation().cast<float>());
  Recognizer recognizer(models_, options_);
  recognizer.AddModel(model);
  EXPECT_THROW(recognizer.AddModel(model), InputError);  // the obj_id is taken

  const CameraIntrinsics intrinsics = CameraIntrinsics::KinectV1();
  const Pose world_from_model(RandomRotation(rng), Eigen::Vector3d(0.1, 0.0, 0.9));
  // Keypoints with their pixels, as the front end gives them.
  auto view = [&](const SyntheticObject& object, const Pose& cam_from_world) {
    FrameWords words = ViewOf(object, cam_from_world * world_from_model, rng);
    for (Keypoint6D& k : words.features.keypoints)
      k.pixel = intrinsics.Project(k.cam_from_keypoint.translation());
    return words;
  };
  auto detected_at_truth = [&](const SceneModel& scene) {
    for (const Detection& d : recognizer.Recognize(scene))
      if (d.obj_id == 3 && PosesNear(d.world_from_model, world_from_model, 2 * kDeg, 0.003))
        return true;
    return false;
  };
  // Scene 1: both sides and the first object beside, 6 frames.
  SceneModel scene(options_.kind, kWords, options_);
  std::vector<SceneKeypoint> keypoints;
  std::vector<DepthView> views;
  std::vector<std::uint64_t> confirmed_cells;  // what a verification of object 3 would confirm
  for (int f = 0; f < 6; ++f) {
    const Pose cam_from_world(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.01 * f, 0, 0));
    FrameWords object =
        Concatenate(view(trained_side, cam_from_world), view(other_side, cam_from_world));
    for (const Keypoint6D& k : object.features.keypoints)
      confirmed_cells.push_back(InlierCell(std::size_t(f), int(std::lround(k.pixel.x())),
                                           int(std::lround(k.pixel.y())), intrinsics.width_px));
    // Another object far to the side in the image (its cells are not confirmed).
    FrameWords clutter = ViewOf(objects_[1], Pose(RandomRotation(rng), {-0.3, 0.1, 1.0}), rng);
    for (Keypoint6D& k : clutter.features.keypoints)
      k.pixel = intrinsics.Project(k.cam_from_keypoint.translation());
    // And keypoints seen past the object, 40 % farther on the same rays: in confirmed
    // cells, not on its surface.
    FrameWords behind = object;
    for (Keypoint6D& k : behind.features.keypoints)
      k.cam_from_keypoint =
          Pose(k.cam_from_keypoint.rotation(), 1.4 * k.cam_from_keypoint.translation());
    const FrameWords all = Concatenate(Concatenate(object, clutter), behind);
    scene.AddFrame(all, cam_from_world.Inverse());
    AppendSceneKeypoints(all, cam_from_world.Inverse(), std::size_t(f), &keypoints);
    views.push_back({cv::Mat(), cv::Mat(), intrinsics, cam_from_world});
  }
  std::sort(confirmed_cells.begin(), confirmed_cells.end());
  ASSERT_TRUE(detected_at_truth(scene));

  // Scene 2: the other side alone. Not found before learning.
  SceneModel other(options_.kind, kWords, options_);
  for (int f = 0; f < 6; ++f) other.AddFrame(view(other_side, Pose::Identity()), Pose::Identity());
  EXPECT_FALSE(detected_at_truth(other));

  Detection detection;
  detection.obj_id = 3;
  detection.world_from_model = world_from_model;
  detection.verified = true;
  detection.score = 0.6;  // below the default min_fit of learning: nothing is learned
  detection.verification.inlier_cells = confirmed_cells;
  EXPECT_TRUE(recognizer.Learn({&detection, 1}, keypoints, views, LearnOptions()).empty());
  detection.verified = false;
  detection.score = 0.9;  // not verified: nothing either
  EXPECT_TRUE(recognizer.Learn({&detection, 1}, keypoints, views, LearnOptions()).empty());
  detection.verified = true;
  const ObjectModel before = recognizer.models().back();
  const std::vector<LearnedDetection> learned =
      recognizer.Learn({&detection, 1}, keypoints, views, LearnOptions());
  ASSERT_EQ(learned.size(), 1u);
  EXPECT_EQ(learned[0].obj_id, 3);
  // Both sides of the object in every frame, none of the clutter beside or behind it.
  EXPECT_EQ(learned[0].votes, 6 * 300);
  const ObjectModel& after = recognizer.models().back();
  EXPECT_EQ(after.training_votes, before.training_votes + 6 * 300);
  EXPECT_EQ(after.training_frames, before.training_frames + 6);
  EXPECT_EQ(after.training_poses, before.training_poses + 1);
  EXPECT_NEAR(after.alpha / after.ComponentCount(), before.alpha / before.ComponentCount(),
              1e-12 * before.alpha);
  EXPECT_EQ(recognizer.models()[0].training_votes, models_[0].training_votes);
  EXPECT_TRUE(detected_at_truth(other)) << "the learned side is not found";
}

INSTANTIATE_TEST_SUITE_P(Kinds, RecognizerTest,
                         ::testing::Values(MixtureKind::kMog6d, MixtureKind::kMopg),
                         [](const auto& info) { return std::string(MixtureKindName(info.param)); });

}  // namespace
}  // namespace posebench::recognizer
