#pragma once
// Point pair features (Drost et al., CVPR 2010) with improvements of Vidal et al. (Sensors 2018):
// a depth-only recognizer beside the MoG one (issue 21). See recognizer/README.md, "PPF".
//
// Model: the object's mesh sampled at tau = 0.05 diameter (one point per voxel, the triangle's
// normal); every ordered pair of sample points is described by
//   F(m1, m2) = (|d|, angle(n1, d), angle(n2, d), angle(n1, n2)),  d = m2 - m1,
// quantized (distance step tau * diameter, angle step 360 / angle_bins deg) into a flat table
// (key -> the pairs with their angle alpha_m about the first point's normal).
// Scene: each frame's depth back-projected with PCL's integral-image normals, the support plane
// removed (PCL RANSAC), voxel-sampled at the model's tau; every reference_stride-th point is a
// reference point paired with its neighbours within the model diameter (a k-d tree, so the cost is
// linear in the scene points). Each pair votes, through the table, for (model point, alpha) in a
// flat accumulator; Vidal's neighbouring bins take the quantization noise. The peak of each
// reference point is a pose; poses are clustered, the best clusters of each frame go, in the world
// frame, to the verification of recognizer/verify (prescreen, ICP, depth-agreement fit, selection),
// over every frame of the scene.
//
// Depth only: colour enters only through the verification's chromaticity check.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/pose.h"
#include "recognizer/method.h"
#include "recognizer/recognizer.h"  // Detection
#include "recognizer/verify/selection.h"
#include "recognizer/verify/surface.h"
#include "recognizer/verify/verification.h"

namespace posebench::recognizer {

// The version of the PPF model file; a file of another version is refused.
inline constexpr std::uint32_t kPpfModelFormatVersion = 1;

struct PpfOptions {
  double sampling_fraction = 0.05;  // tau: sampling voxel and distance step, fraction of diameter
  int angle_bins = 30;              // angle step 360 / angle_bins deg (Drost: 30, 12 deg)
  int reference_stride = 5;         // every n-th scene point is a reference point (Drost: 5)
  // Vidal: each feature dimension whose value lies within a quarter step of a bin edge also looks
  // up the neighbouring bin (neighbor_bins); each vote also goes to the nearer neighbouring alpha
  // bin (neighbor_alpha).
  // Measured on YCB clutter, single frame: both off 0.54 recall at 0.85 precision, 0.8 s per frame;
  // both on 0.57 at 0.87, 3.8 s (4 x the votes); alpha alone 0.48 at 0.84. Off by default.
  bool neighbor_bins = false;
  bool neighbor_alpha = false;
  // A table key holding more pairs than this is walked with a stride (each vote weighing the
  // stride): coplanar pairs of a box face would otherwise cost most of the time for little
  // evidence. 0 = no limit.
  int max_pairs_per_key = 64;
  bool remove_plane = true;        // the scene's dominant plane (the support) is removed first
  double plane_distance_m = 0.01;  // RANSAC inlier distance of the plane
  double min_depth_m = 0.1, max_depth_m = 4.5;  // scene pixels outside are ignored
  // Pose clustering: poses within this fraction of the diameter and this angle join a cluster.
  double cluster_translation_fraction = 0.1;
  double cluster_rotation_deg = 24;
  // Clusters of each object per voted frame that go to the prescreen, most votes first. In
  // clutter the votes rank the right pose of a small object far down (most reference points lie
  // on other surfaces), the prescreen's depth agreement ranks it well: measured on YCB clutter,
  // single frame, 24 clusters found 0.54 at precision 0.85, all of them (~500 per object) 0.76 at
  // 0.90, for 1 ms more.
  int clusters_per_frame = 1000;
  int frames = 4;             // frames of a scene that vote (spread evenly); all verify
  int prescreen_views = 4;    // views of the prescreen (spread evenly)
  int verify_hypotheses = 8;  // per object: the best distinct prescreened ones are refined
  // ... at most this many within half the object's extent of each other. A small object laid
  // into a large one's face explains that face as well as the large one does; without a limit
  // such variants of one wrong place took every slot (a standing box lost to poses inside the
  // flat box beside it).
  int hypotheses_per_place = 2;
  SelectionOptions selection;  // refinement, axis turns, fit threshold, competition
  int threads = 0;             // 0 = one per core; never changes the output
  void Check() const;
};

// One object: its sample for voting and its surface for verification, in the model frame.
struct PpfModel {
  int obj_id = 0;
  std::string name;
  double diameter_m = 0;
  double extent_m = 0;    // largest side of the mesh's bounding box
  double sampling_m = 0;  // tau * diameter: the sample's voxel and the distance step
  int angle_bins = 30;    // of the table the model was trained for
  SurfaceSample sample;   // voting points and normals
  SurfaceSample surface;  // verification (DefaultSurfaceSpacingM)
};

PpfModel TrainPpfModel(int obj_id, std::string name, const Mesh& mesh, const PpfOptions& options);

// Files: `obj_{obj_id:06d}.ppfmodel` in a models folder (the pair table is rebuilt on load: it is
// fast to build and large to store).
void SavePpfModel(const PpfModel& model, const std::filesystem::path& path);
PpfModel LoadPpfModel(const std::filesystem::path& path);
std::filesystem::path PpfModelPath(const std::filesystem::path& models_dir, int obj_id);

struct PpfStats {
  long long scene_points = 0;     // voxel-sampled scene points, summed over objects and frames
  long long pairs = 0;            // scene point pairs described
  long long votes = 0;            // accumulator increments
  int hypotheses = 0;             // clustered poses sent to the prescreen
  int verified = 0;               // refined and scored
  double preparation_s = 0;       // normals, plane, sampling (wall)
  double voting_cpu_s = 0;        // voting and clustering, CPU (summed over threads)
  double verification_cpu_s = 0;  // prescreen and refinement, CPU
  double seconds = 0;             // wall time of the whole recognition
};

class PpfRecognizer {
 public:
  PpfRecognizer(std::vector<PpfModel> models, PpfOptions options);
  ~PpfRecognizer();
  PpfRecognizer(PpfRecognizer&&) noexcept;
  PpfRecognizer& operator=(PpfRecognizer&&) noexcept;
  const std::vector<PpfModel>& models() const;
  const PpfOptions& options() const;
  // The objects in the views (depth, color for the verification, cam_from_world; one view with
  // the identity pose for a single frame), best first, poses in the world frame.
  std::vector<Detection> Recognize(std::span<const DepthView> views,
                                   PpfStats* stats = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The points PPF votes on, before its voxel sampling: a frame's pixels back-projected, with PCL's
// integral-image normals (toward the camera), the support plane removed when options.remove_plane
// and found. Camera frame. For benchmarks that give another detector the same input.
struct PpfSceneCloud {
  std::vector<Eigen::Vector3f> points_in_cam, normals_in_cam;
  bool support_removed = false;
};
PpfSceneCloud PrepareSceneCloud(const DepthView& view, const PpfOptions& options);

// Every *.ppfmodel of a folder, sorted by obj_id. Throws InputError when there is none or a file is
// unreadable, of another version or corrupt.
std::vector<PpfModel> LoadPpfModels(const std::filesystem::path& models_dir);

// The PPF recognizer behind recognizer/method.h: a scene session keeps its frames' depth and
// recognizes from all of them.
std::unique_ptr<Method> MakePpfMethod(std::vector<PpfModel> models, PpfOptions options);

}  // namespace posebench::recognizer
