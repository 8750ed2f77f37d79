#include "pipelines/benchmarks/ppf_benchmark.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/surface_matching.hpp>

#include "core/bop/bop_dataset.h"
#include "core/error.h"
#include "core/util.h"
#include "eval/pose_error.h"
#include "pipelines/recognize/dataset_frames.h"
#include "recognizer/ppf/ppf.h"

namespace posebench::pipelines {
using eval::Add;
using eval::AddS;
using eval::ModelPointsM;
using internal::Format;
using internal::RecognizerInput;
using internal::SecondsSince;

void PpfBenchmarkOptions::Check() const {
  if (data_dir.empty()) throw InputError("--data: no dataset given");
  if (frames < 1) throw InputError("--frames: must be >= 1, got " + std::to_string(frames));
  if (!(min_visib >= 0 && min_visib <= 1)) throw InputError("--min-visib: must be in [0, 1]");
  if (threads < 0) throw InputError("--threads: must be >= 0");
}

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// N x 6 float rows (x y z nx ny nz), OpenCV's point cloud layout.
cv::Mat CloudMat(const std::vector<Eigen::Vector3f>& points,
                 const std::vector<Eigen::Vector3f>& normals) {
  cv::Mat m(int(points.size()), 6, CV_32F);
  for (int i = 0; i < m.rows; ++i) {
    const Eigen::Vector3f& p = points[std::size_t(i)];
    const Eigen::Vector3f& n = normals[std::size_t(i)];
    float* row = m.ptr<float>(i);
    row[0] = p.x(), row[1] = p.y(), row[2] = p.z();
    row[3] = n.x(), row[4] = n.y(), row[5] = n.z();
  }
  return m;
}

struct Tally {
  int instances = 0, found = 0, estimates = 0, correct = 0;
  int found_adds = 0, correct_adds = 0;  // the same with ADD-S for every object
  std::vector<double> frame_seconds;
  double train_seconds = 0;
};

struct Object {
  int obj_id = 0;
  double diameter_m = 0;
  bool symmetric = false;
  std::vector<Eigen::Vector3d> points_m;  // for ADD(-S)
};

// Scores one method's estimates (at most one per object) against a frame's instances.
// With every_symmetric, ADD-S for every object: a pose flipped onto the same shape counts (what
// geometry alone can tell; the issue measured OpenCV's detector so).
void Score(const std::vector<std::pair<int, Pose>>& estimates, const BopFrame& frame,
           const std::map<int, Object>& objects, double min_visib, bool every_symmetric,
           Tally* tally) {
  std::vector<char> taken(frame.gt.size(), 0);
  int& found = every_symmetric ? tally->found_adds : tally->found;
  int& correct = every_symmetric ? tally->correct_adds : tally->correct;
  if (!every_symmetric) {
    for (std::size_t g = 0; g < frame.gt.size(); ++g)
      if (frame.gt_info.size() <= g || frame.gt_info[g].visib_fract >= min_visib)
        ++tally->instances;
    tally->estimates += int(estimates.size());
  }
  for (const auto& [obj_id, cam_from_model] : estimates) {
    const Object& object = objects.at(obj_id);
    double best = 1e30;
    std::size_t best_g = frame.gt.size();
    for (std::size_t g = 0; g < frame.gt.size(); ++g) {
      if (frame.gt[g].obj_id != obj_id || taken[g]) continue;
      const double e = object.symmetric
                           ? AddS(cam_from_model, frame.gt[g].cam_from_model, object.points_m)
                           : Add(cam_from_model, frame.gt[g].cam_from_model, object.points_m);
      if (e < best) best = e, best_g = g;
    }
    if (best_g < frame.gt.size() && best < 0.1 * object.diameter_m) {
      taken[best_g] = 1;
      ++correct;
      if (frame.gt_info.size() <= best_g || frame.gt_info[best_g].visib_fract >= min_visib) ++found;
    }
  }
}

}  // namespace

int RunPpfBenchmark(const PpfBenchmarkOptions& options, std::ostream& out) {
  options.Check();
  const BopReader reader(options.data_dir);
  const std::map<int, BopModelInfo> infos = reader.ReadModelsInfo();
  if (infos.empty()) throw InputError(reader.root() / "models", "no objects in models_info.json");

  // The frames: spread evenly over every image of the split, in scene order.
  std::vector<std::pair<int, int>> images;  // scene_id, im_id
  std::map<int, BopScene> scenes;
  for (int scene_id : reader.SceneIds(options.split)) {
    scenes[scene_id] = reader.ReadScene(options.split, scene_id);
    for (int im_id : scenes[scene_id].ImageIds()) images.emplace_back(scene_id, im_id);
  }
  if (images.empty())
    throw InputError(reader.root() / options.split, "no images in split '" + options.split + "'");
  const std::size_t count = std::min(images.size(), std::size_t(options.frames));
  std::vector<std::pair<int, int>> chosen;
  for (std::size_t i = 0; i < count; ++i) chosen.push_back(images[i * images.size() / count]);

  // Training, both from the meshes: OpenCV's detector gets our voting sample (0.05 d, the mesh
  // normals), which it samples again at its own 0.05 step. (Given the 4x finer verification
  // sample, its training ran over 10 minutes on the first YCB object: its hash table walks its
  // chains on every insert.)
  recognizer::PpfOptions ppf;
  ppf.threads = options.threads;
  std::vector<recognizer::PpfModel> models;
  std::map<int, Object> objects;
  std::map<int, std::unique_ptr<cv::ppf_match_3d::PPF3DDetector>> opencv;
  Tally ours, theirs;
  const std::map<int, BopModelSource> sources = reader.ReadModelSources();
  for (const auto& [obj_id, info] : infos) {
    const Mesh mesh = reader.ReadModel(obj_id);
    auto start = std::chrono::steady_clock::now();
    models.push_back(
        recognizer::TrainPpfModel(obj_id, internal::ObjectName(sources, obj_id), mesh, ppf));
    ours.train_seconds += SecondsSince(start);
    objects[obj_id] = {obj_id, info.diameter_m,
                       !info.symmetries.discrete.empty() || !info.symmetries.continuous.empty(),
                       ModelPointsM(mesh)};
    if (options.opencv) {
      const recognizer::SurfaceSample& s = models.back().sample;
      const cv::Mat cloud = CloudMat(s.points_in_model, s.normals_in_model);
      start = std::chrono::steady_clock::now();
      opencv[obj_id] = std::make_unique<cv::ppf_match_3d::PPF3DDetector>(0.05, 0.05);
      opencv[obj_id]->trainModel(cloud);
      theirs.train_seconds += SecondsSince(start);
      out << "trained OpenCV's detector for obj " << obj_id << " in "
          << Format("%.1f", SecondsSince(start)) << " s" << std::endl;
    }
  }
  std::map<int, const recognizer::PpfModel*> models_by_id;
  for (const recognizer::PpfModel& model : models) models_by_id[model.obj_id] = &model;
  const auto tables_start = std::chrono::steady_clock::now();
  const recognizer::PpfRecognizer recognizer(models, ppf);
  const double tables_s = SecondsSince(tables_start);

  const auto cloud_points = [&](const recognizer::DepthView& view) {
    return recognizer::PrepareSceneCloud(view, ppf).points_in_cam.size();
  };
  const BopFrameParts parts{true, true, false};
  for (const auto& [scene_id, im_id] : chosen) {
    const BopFrame frame = reader.ReadFrame(options.split, scenes.at(scene_id), im_id, parts);
    const RgbdFrame& rgbd = RecognizerInput(reader, options.split, frame, scene_id);
    const std::vector<recognizer::DepthView> views{
        {rgbd.depth_m, rgbd.color_bgr, rgbd.intrinsics, Pose()}};
    std::vector<int> present;
    for (const BopGroundTruth& gt : frame.gt)
      if (std::find(present.begin(), present.end(), gt.obj_id) == present.end())
        present.push_back(gt.obj_id);
    std::sort(present.begin(), present.end());

    auto start = std::chrono::steady_clock::now();
    const std::vector<recognizer::Detection> detections = recognizer.Recognize(views);
    ours.frame_seconds.push_back(SecondsSince(start));
    std::vector<std::pair<int, Pose>> best_ours;
    for (int obj_id : present)
      for (const recognizer::Detection& d : detections)  // best first
        if (d.obj_id == obj_id) {
          best_ours.emplace_back(obj_id, d.world_from_model);
          break;
        }
    for (bool every_symmetric : {false, true})
      Score(best_ours, frame, objects, options.min_visib, every_symmetric, &ours);

    if (options.opencv) {
      const recognizer::PpfSceneCloud scene = recognizer::PrepareSceneCloud(views[0], ppf);
      const cv::Mat cloud = CloudMat(scene.points_in_cam, scene.normals_in_cam);
      Eigen::AlignedBox3f box;
      for (const Eigen::Vector3f& p : scene.points_in_cam) box.extend(p);
      const double diagonal_m = scene.points_in_cam.empty() ? 1.0 : double(box.diagonal().norm());
      std::vector<std::pair<int, Pose>> best_theirs;
      start = std::chrono::steady_clock::now();
      for (int obj_id : present) {
        if (cloud.rows < 3) break;
        std::vector<cv::ppf_match_3d::Pose3DPtr> results;
        // OpenCV samples the scene at a step relative to the scene cloud's bounding-box diagonal:
        // chosen so that it equals the model's step, as ours does (its default, 0.05 of the
        // scene, is a 7-10 cm voxel at these distances, and found nothing).
        const double relative = models_by_id.at(obj_id)->sampling_m / diagonal_m;
        opencv.at(obj_id)->match(cloud, results, 1.0 / 5.0, relative);
        if (results.empty()) continue;  // sorted by votes, most first
        const cv::Matx44d& m = results.front()->pose;
        Eigen::Matrix3d r;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) r(i, j) = m(i, j);
        best_theirs.emplace_back(obj_id, Pose(Eigen::Quaterniond(r).normalized(),
                                              Eigen::Vector3d(m(0, 3), m(1, 3), m(2, 3))));
      }
      theirs.frame_seconds.push_back(SecondsSince(start));
      for (bool every_symmetric : {false, true})
        Score(best_theirs, frame, objects, options.min_visib, every_symmetric, &theirs);
    }
    // One line per frame: the bench runs minutes with OpenCV's detector.
    out << "scene " << scene_id << " image " << im_id << ": " << cloud_points(views[0])
        << " scene points; ppf " << Format("%.2f", ours.frame_seconds.back()) << " s";
    if (options.opencv) out << ", opencv " << Format("%.1f", theirs.frame_seconds.back()) << " s";
    out << std::endl;
  }

  const auto print = [&](const char* name, const Tally& t) {
    char line[256];
    std::snprintf(line, sizeof(line),
                  "%-10s recall %.3f (%d / %d)  precision %.3f (%d / %d)  training %.2f s per "
                  "object  %.3f s per frame (median of %zu)\n",
                  name, t.instances ? double(t.found) / t.instances : 0.0, t.found, t.instances,
                  t.estimates ? double(t.correct) / t.estimates : 0.0, t.correct, t.estimates,
                  t.train_seconds / double(std::max<std::size_t>(1, objects.size())),
                  Median(t.frame_seconds), t.frame_seconds.size());
    out << line;
    std::snprintf(line, sizeof(line),
                  "%-10s with ADD-S for every object: recall %.3f, precision %.3f\n", "",
                  t.instances ? double(t.found_adds) / t.instances : 0.0,
                  t.estimates ? double(t.correct_adds) / t.estimates : 0.0);
    out << line;
  };
  out << "bench ppf: " << chosen.size() << " single frames of " << options.data_dir.string() << ", "
      << objects.size() << " objects, the objects of each frame known, best estimate per "
      << "object, ADD(-S) < 0.1 d (instances visible >= " << Format("%.2f", options.min_visib)
      << ")\n";
  print("ppf", ours);
  out << "           pair tables built (at load) in " << Format("%.2f", tables_s) << " s for "
      << objects.size() << " objects\n";
  if (options.opencv) {
    print("opencv", theirs);
    const double ratio = Median(ours.frame_seconds) > 0
                             ? Median(theirs.frame_seconds) / Median(ours.frame_seconds)
                             : 0;
    out << "opencv / ppf time per frame: " << Format("%.1f", ratio) << " x\n";
  }
  return 0;
}

}  // namespace posebench::pipelines
