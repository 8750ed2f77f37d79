// The MoG recognizer behind recognizer/method.h: a scene session is a SceneModel fed every frame's
// keypoints, with the frames' depth kept for the verification.

#include <chrono>

#include "core/util.h"
#include "recognizer/method.h"

namespace posebench::recognizer {
namespace {

class MogSession : public SceneSession {
 public:
  MogSession(const Vocabulary& vocabulary, const Recognizer& recognizer)
      : vocabulary_(vocabulary),
        recognizer_(recognizer),
        scene_(recognizer.options().kind, vocabulary.size(), recognizer.options()) {}

  void AddFrame(const RgbdFrame& frame, const Pose& cam_from_world,
                FrameSeconds* seconds) override {
    const auto start = std::chrono::steady_clock::now();
    const FrameWords words = DescribeFrame(frame, vocabulary_, recognizer_.options());
    const double features_s = SecondsSince(start);
    const auto integration_start = std::chrono::steady_clock::now();
    scene_.AddFrame(words, cam_from_world.Inverse());
    if (recognizer_.Verifies())
      views_.push_back({frame.depth_m, frame.color_bgr, frame.intrinsics, cam_from_world});
    if (seconds) *seconds = {features_s, SecondsSince(integration_start)};
  }

  std::vector<Detection> Recognize(RecognitionSeconds* seconds) override {
    RecognitionStats stats;
    std::vector<Detection> detections = recognizer_.Recognize(scene_, views_, &stats);
    scene_.ResetRecentWords();
    if (seconds)
      *seconds = {stats.seconds, stats.cost.correlation_s, stats.cost.modes_s,
                  stats.verification_s + stats.cost.prescreen_s};
    return detections;
  }

 private:
  const Vocabulary& vocabulary_;
  const Recognizer& recognizer_;
  SceneModel scene_;
  std::vector<DepthView> views_;
};

class MogMethod : public Method {
 public:
  MogMethod(Vocabulary vocabulary, std::vector<ObjectModel> models, RecognizerOptions options)
      : vocabulary_(std::move(vocabulary)), recognizer_(std::move(models), std::move(options)) {}
  std::string name() const override {
    return std::string(MixtureKindName(recognizer_.options().kind));
  }
  int model_count() const override { return int(recognizer_.models().size()); }
  std::unique_ptr<SceneSession> NewScene() const override {
    return std::make_unique<MogSession>(vocabulary_, recognizer_);
  }

 private:
  Vocabulary vocabulary_;
  Recognizer recognizer_;
};

}  // namespace

std::unique_ptr<Method> MakeMogMethod(Vocabulary vocabulary, std::vector<ObjectModel> models,
                                      RecognizerOptions options) {
  return std::make_unique<MogMethod>(std::move(vocabulary), std::move(models), std::move(options));
}

}  // namespace posebench::recognizer
