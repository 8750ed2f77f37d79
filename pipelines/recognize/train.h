#pragma once
// `posebench train`: one MoG model per object from turntable sequences (a BOP dataset), with
// the thresholds calibrated on held-out frames.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/pose.h"
#include "core/rgbd_frame.h"
#include "pipelines/recognize/dataset_frames.h"  // DefaultVocabularyPath
#include "pipelines/recognize/fit_calibration.h"
#include "recognizer/liu/liu.h"
#include "recognizer/method.h"
#include "recognizer/recognizer.h"

namespace posebench::pipelines {

// The calibration scenes' seed: its own, so that they never repeat a user's test scenes of the
// same meshes (make-scene of them with a small seed would).
inline constexpr std::uint64_t kFitCalibrationSeed = 0x666974636c7574;  // "fitclut"

struct TrainOptions {
  std::filesystem::path data_dir;    // a BOP dataset written by `posebench turntable`
  std::filesystem::path out_dir;     // the models folder
  std::string method = "mopg";       // mog6d (seed 000) | mopg (seed 001)
  std::filesystem::path vocabulary;  // empty = DefaultVocabularyPath()
  std::string split = "train";       // the split holding the training sequences
  bool use_noisy_poses = false;      // camera poses from posebench.json's perturbed trajectory
  // The defaults are the best measured settings (recognizer/README.md); `--preset paper` gives
  // seed 000's rule (word ratio 0.8, every component kept).
  double word_ratio = 1.0;  // a keypoint votes when its nearest word is d1 <= ratio * d2
  double sift_contrast_threshold = 0.04;  // SIFT's contrast threshold (OpenCV default 0.04)
  double min_votes = 2;                   // components of fewer votes are dropped from the models
  int max_model_kib = 1024;               // then the fewest-vote ones until a file fits (0 = any)
  bool global_features = false;           // seed 001's global features vote beside the keypoints
  bool shape_keypoints = false;           // keypoints from the depth's shape vote beside them
  int calibration_every = 9;              // one frame in this many is held out to calibrate alpha
  int calibration_views = 4;              // held-out frames (consecutive) per calibration scene
  std::vector<int> obj_ids;               // objects to train (empty = all of models_info.json)
  int threads = 0;                        // 0 = one per core; never changes the output
  // A MoG models folder to add this dataset's objects to (incremental learning, issue 24): the
  // objects are trained with the folder's vocabulary and settings (method, word ratio, SIFT
  // contrast, min votes, size limit), their thresholds from its kappa (no calibration; every frame
  // trains), and out_dir receives the folder's models and the new ones. An obj_id the folder
  // already holds is refused (`recognize --learn` improves a model).
  std::filesystem::path add_to;
  // The verification's fit threshold calibrated in rendered clutter of the training meshes (new
  // folders; --add-to keeps the folder's). scenes 0 = none (recognize then uses 0.5), < 0 = the
  // method's default (fit_calibration.h).
  FitCalibrationOptions fit_calibration{.scenes = -1, .seed = kFitCalibrationSeed};
  // tang: "reconstructed" (the paper's Poisson mesh of the merged views) or "exact" (the
  // dataset's mesh and visible masks).
  std::string tang_geometry = "reconstructed";
  // liu: the encoder, sampling and database settings (recognizer/liu/liu.h; --liu-* flags).
  recognizer::LiuTrainOptions liu;
  bool overwrite = false;  // allow a non-empty out_dir
  bool quiet = false;      // no progress bar
  void Check() const;
};
struct TrainSummary {
  int objects = 0, frames = 0, calibration_frames = 0;
  // Keypoints of the training frames: SIFT detections inside the masks, the drops of the 6-DoF
  // lift, the ambiguous word assignments, and the votes that remain.
  long long detected = 0, dropped_no_depth = 0, dropped_grazing = 0, dropped_edge = 0;
  long long ambiguous = 0, votes = 0;
  long long shape_votes = 0;  // of the votes, those of keypoints from shape (--shape-keypoints)
  double seconds = 0;         // wall time of reading, features and integration (not calibration)
  double calibration_seconds = 0;
  double FramesPerSecond() const { return seconds > 0 ? frames / seconds : 0; }
};
TrainSummary RunTrain(const TrainOptions& options, std::ostream* log);

// The MoG models of RunTrain from views supplied by the caller (the dataset's frames for the CLI,
// frames in memory for the Python module): the same models for the same views in the same order.
struct MogTrainingObject {
  int obj_id = 0;
  std::string name;
  std::size_t views = 0;   // TrainingViewSource indices 0 .. views - 1
  int training_poses = 1;  // distinct placements the views show (ObjectModel::training_poses)
};
using recognizer::TrainingView;
// View `index` of objects[object]; called from several threads at once.
using TrainingViewSource = std::function<TrainingView(std::size_t object, std::size_t index)>;
// objects[object]'s mesh in the BOP model frame (the verification's surface and the extent).
using ModelMeshSource = std::function<Mesh(std::size_t object)>;
struct MogTraining {
  std::vector<recognizer::ObjectModel> models;
  std::vector<int> dropped_for_size;  // per model: components dropped to fit max_model_kib
  recognizer::CalibrationSummary calibrated;
  int calibration_scenes = 0;
  TrainSummary summary;
};
// Uses options' calibration_every, calibration_views, max_model_kib, threads and quiet. With
// base_kappa the thresholds come from it and every view trains (--add-to); otherwise one view in
// calibration_every is held out to calibrate them (CalibrateThresholds).
MogTraining TrainMogModels(const std::vector<MogTrainingObject>& objects,
                           const TrainingViewSource& view, const ModelMeshSource& model_mesh,
                           const recognizer::Vocabulary& vocabulary,
                           const recognizer::RecognizerOptions& recognizer_options,
                           const TrainOptions& options, std::optional<double> base_kappa);

// The vocabulary and recognizer settings RunTrain trains with (InputError naming the vocabulary
// file when it is unreadable or not of SIFT words).
std::filesystem::path TrainingVocabularyPath(const TrainOptions& options);
recognizer::Vocabulary LoadTrainingVocabulary(const TrainOptions& options);
recognizer::RecognizerOptions TrainingRecognizerOptions(const TrainOptions& options);

}  // namespace posebench::pipelines
