#pragma once
// Seed 003 (Liu, Cong, Yang & Tang: farthest-point spheres, a learned stacked point feature, 6-D
// voting and ICP) as a recognizer behind recognizer/method.h (issue 23). The steps and every
// choice the paper leaves open: recognizer/README.md, "Liu"; the research notes: liu/PLAN.md.
//
// Training, from each object's views with their camera poses (the turntable dataset): per view,
// FPS keypoints on the object's mask, a sphere of radius r around each, its points' normalized
// features (liu_sampling.h). The encoder (encoder.h) is trained on spheres of all objects, then
// every sphere's descriptor goes into the object's database with its 6-D annotation: the model's
// rotation and the offset from the keypoint to the model's center.
// Recognition, per frame: FPS keypoints of the scene (the support plane removed), their spheres'
// descriptors, the nearest database entries within the object's search radius; each votes
// weight exp(-||f - f'||) for a pose; votes are summed in 6-D cells, the cells above the tau
// quantile of their weights become candidates, refined (ICP) and accepted by their overlap with the
// depth (verify/).
//
// Every sphere is expressed in its keypoint's ray frame: turned so that the ray from the camera
// through the keypoint is the optical axis. Then a view of the object off the image center
// matches a training view taken at the center (a departure from the paper, README "Liu").

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/mesh.h"
#include "core/pose.h"
#include "recognizer/features/organized_cloud.h"
#include "recognizer/liu/encoder.h"
#include "recognizer/method.h"
#include "recognizer/verify/selection.h"
#include "recognizer/verify/surface.h"
#include "recognizer/verify/verification.h"

namespace posebench::recognizer {

inline constexpr std::uint32_t kLiuModelFormatVersion = 1;

// How spheres are cut and described: one for a models folder, used alike in training and
// recognition.
struct LiuSampling {
  float radius_m = 0.02f;       // r
  int points_per_sphere = 256;  // n
  int candidate_stride_px = 3;  // keypoint candidates: every n-th pixel row and column
  int sphere_stride_px = 2;     // a sphere's points: every n-th pixel of its image window
  double min_depth_m = 0.1, max_depth_m = 4.5;
  void Check() const;
};

struct LiuTrainOptions {
  std::string config = "default";    // encoder widths (encoder_config.h)
  double radius_fraction = 1.0 / 3;  // r = this x the median of the objects' shortest box edges
  double radius_m = 0;               // > 0: r itself
  int points_per_sphere = 256;       // n
  int candidate_stride_px = 3;
  int sphere_stride_px = 2;
  int keypoints_per_view = 512;  // t_m
  int max_views = 96;            // per object, spread evenly over its views
  int inplane_turns = 1;         // database copies turned about the optical axis
  int train_spheres_per_object = 4000;
  int epochs = 10;
  int batch = 4;
  float learning_rate = 1e-3f;
  double radius_quantile = 0.9;  // R_o: this quantile of held-out spheres' nearest distances
  std::uint64_t seed = 0;
  int threads = 0;
  void Check() const;
};

// One object: its database (entries of its spheres) and its surface for the verification.
struct LiuObject {
  int obj_id = 0;
  std::string name;
  double diameter_m = 0;
  double extent_m = 0;  // largest side of the mesh's bounding box
  Eigen::Vector3f center_in_model = Eigen::Vector3f::Zero();  // the bounding box's center
  SurfaceSample surface;
  int views = 0;
  // Entries: descriptor (row), the model's rotation in the sphere's ray frame and the offset from
  // the keypoint to center_in_model in that frame (meters).
  cv::Mat descriptors;  // CV_32F, entries x descriptor size
  std::vector<Eigen::Quaternionf> ray_from_model;
  std::vector<Eigen::Vector3f> center_offset_in_ray;
  float search_radius = 0;  // R_o in descriptor space; 0 = the nearest neighbours only
};

struct LiuModelSet {
  LiuEncoder encoder;
  LiuSampling sampling;
  std::vector<LiuObject> objects;
};

// One object to train: its mesh (for the box, the diameter, the surface) and its views.
struct LiuTrainObject {
  int obj_id = 0;
  std::string name;
  const Mesh* mesh = nullptr;
  std::size_t view_count = 0;
  std::function<TrainingView(std::size_t)> view;  // thread-safe
};

struct LiuTrainStats {
  float initial_loss = 0, final_loss = 0;
  std::vector<float> epoch_loss;
  int training_spheres = 0;
  long long entries = 0;
  double spheres_s = 0, training_s = 0, database_s = 0;
};

LiuModelSet TrainLiuModels(std::span<const LiuTrainObject> objects, const LiuTrainOptions& options,
                           LiuTrainStats* stats = nullptr);

// Files: `liu_encoder.pbliu` (the encoder and the sampling) and `obj_{obj_id:06d}.liumodel`.
void SaveLiuModels(const LiuModelSet& set, const std::filesystem::path& models_dir);
// InputError naming the file when one is missing, unreadable, of another version or corrupt.
LiuModelSet LoadLiuModels(const std::filesystem::path& models_dir);
std::filesystem::path LiuModelPath(const std::filesystem::path& models_dir, int obj_id);

struct LiuOptions {
  int keypoints = 4096;          // t_s
  std::string sampling = "fps";  // keypoints by "fps" or "random" (the paper's RS baseline)
  int neighbors = 16;            // nearest entries per object and sphere
  double tau = 0.9;              // the share of non-empty cells rejected (lowest weights)
  double translation_bin_fraction = 0.1;  // cell side in translation, of the diameter
  double rotation_bin_deg = 30;           // cell side of each Euler angle
  int max_cells = 64;                     // per object, to the prescreen, best first
  int verify_hypotheses = 8;              // per object, refined and scored
  int hypotheses_per_place = 2;
  bool remove_plane = true;
  double plane_distance_m = 0.01;
  int frames = 4;             // frames of a scene that vote (spread evenly); all verify
  int prescreen_views = 4;    // views of the prescreen (spread evenly)
  bool exact_search = false;  // linear search (tests) instead of FLANN's k-d forest
  int flann_trees = 4, flann_checks = 128;
  SelectionOptions selection;  // ICP, fit (the paper's overlap: 0.8), competition
  std::uint64_t seed = 0;      // random keypoint sampling
  int threads = 0;             // 0 = one per core; never changes the output
  LiuOptions();
  void Check() const;
};

// Where a Recognize call's time went (the paper's Tab. 5 stages), wall seconds unless CPU.
struct LiuStats {
  int keypoints = 0;
  long long votes = 0;
  int cells = 0, candidates = 0, verified = 0;
  double seconds = 0;             // the whole call
  double cloud_s = 0;             // normals and the support plane
  double sampling_s = 0;          // FPS keypoints, spheres and their features
  double encoder_s = 0;           // the descriptors
  double search_s = 0;            // nearest entries and votes
  double cells_s = 0;             // 6-D cells, tau, candidate poses
  double verification_s = 0;      // prescreen, ICP, fit, selection
  double voting_cpu_s = 0;        // search and cells, CPU (summed over threads)
  double verification_cpu_s = 0;  // prescreen and refinement, CPU
};

class LiuRecognizer {
 public:
  LiuRecognizer(LiuModelSet models, LiuOptions options);
  ~LiuRecognizer();
  LiuRecognizer(LiuRecognizer&&) noexcept;
  LiuRecognizer& operator=(LiuRecognizer&&) noexcept;
  const LiuModelSet& models() const;
  // The objects in the views (one view with the identity pose for a single frame), best first,
  // poses in the world frame.
  std::vector<Detection> Recognize(std::span<const DepthView> views,
                                   LiuStats* stats = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

std::unique_ptr<Method> MakeLiuMethod(LiuModelSet models, LiuOptions options);

// The spheres of one view, for training and recognition: keypoints (pixel indices) and their
// features in each keypoint's ray frame (counts[i] points of kLiuPointFeatures floats each).
struct LiuViewSpheres {
  std::vector<int> keypoints;
  std::vector<int> counts;
  std::vector<float> features;
  std::vector<Eigen::Quaternionf> ray_from_cam;  // per keypoint
  std::vector<Eigen::Vector3f> keypoints_in_cam;
};
// cloud: the view's (features/organized_cloud.h); keep: CV_8U mask of the pixels that may be used
// (empty: all); keypoint_sampling "fps" or "random"; fill: every sphere to n points (training).
LiuViewSpheres CutViewSpheres(const OrganizedCloud& cloud, const cv::Mat& color_bgr,
                              const CameraIntrinsics& intrinsics, const cv::Mat& keep,
                              const LiuSampling& sampling, int keypoints,
                              const std::string& keypoint_sampling, bool fill, std::uint64_t seed);

}  // namespace posebench::recognizer
