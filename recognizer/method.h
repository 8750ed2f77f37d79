#pragma once
// The one interface every recognition method implements (issue 21), so that the jobs, suites and
// reports never branch on the method. A method holds its trained models; a scene is a session fed
// its frames in order (with camera poses, or one frame with the identity for single-frame
// recognition) and asked for detections whenever the caller wants them (once per scene, or online
// every N frames). Inputs are RgbdFrames and poses: nothing simulator-specific.
//
// Methods: "mopg" / "mog6d" (recognizer.h, seeds 000/001), "ppf" (ppf/ppf.h), "tang" (seed 002,
// tang/tang.h) and "liu" (seed 003, liu/liu.h). Models are made and loaded by the train and
// recognize jobs (pipelines/recognize/methods.h).

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/pose.h"
#include "core/rgbd_frame.h"
#include "recognizer/recognizer.h"  // Detection

namespace posebench::recognizer {

// Where one frame's and one recognition's time went (zero where a method has no such stage).
struct FrameSeconds {
  double features_s = 0;     // describing the frame (keypoints, normals), wall
  double integration_s = 0;  // adding it to the scene's state, wall
};
struct RecognitionSeconds {
  double seconds = 0;             // the Recognize call, wall
  double correlation_cpu_s = 0;   // hypothesis generation (MoG: cross-correlation; PPF: voting)
  double modes_cpu_s = 0;         // MoG: mode finding
  double verification_cpu_s = 0;  // prescreen, refinement and scoring
};

// One view of an object for training: the frame's images and camera, the object's visible mask
// (CV_8U 0/255) and its pose in the camera (BOP model frame).
struct TrainingView {
  RgbdFrame rgbd;
  cv::Mat mask;
  Pose cam_from_model;
};

class SceneSession {
 public:
  virtual ~SceneSession() = default;
  // The next frame of the scene. cam_from_world places it in the scene's world frame.
  virtual void AddFrame(const RgbdFrame& frame, const Pose& cam_from_world,
                        FrameSeconds* seconds) = 0;
  // The detections given every frame so far, best first, poses world_from_model.
  virtual std::vector<Detection> Recognize(RecognitionSeconds* seconds) = 0;
  // Incremental learning: folds detections this session's Recognize returned back into the
  // method's models, which the method's later scenes then use (so a learning method's scenes run
  // one after another). Methods made without learning, and methods that cannot learn, add nothing.
  virtual std::vector<LearnedDetection> Learn(std::span<const Detection> /*detections*/) {
    return {};
  }
};

class Method {
 public:
  virtual ~Method() = default;
  virtual std::string name() const = 0;
  virtual int model_count() const = 0;
  virtual std::unique_ptr<SceneSession> NewScene() const = 0;
};

// The MoG recognizer behind the interface (its outputs unchanged). With `learn`, its sessions
// learn (Recognizer::Learn): they keep their frames' keypoints, and Learn changes the models.
std::unique_ptr<Method> MakeMogMethod(Vocabulary vocabulary, std::vector<ObjectModel> models,
                                      RecognizerOptions options,
                                      std::optional<LearnOptions> learn = std::nullopt);
// The models of a method made by MakeMogMethod as they are now (after learning); empty for
// another method.
std::vector<ObjectModel> MogModels(const Method& method);

}  // namespace posebench::recognizer
