// The posebench executable. Each subcommand only parses its flags and calls a typed function in
// a library (posebench::tools, core, sim), so tests call those functions directly.
// Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input (one line on stderr).

#include <malloc.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>

#include <CLI/CLI.hpp>

#include "core/error.h"
#include "pipelines/datagen/make_scene.h"
#include "sim/shapes/procedural_objects.h"
#include "pipelines/benchmarks/settle_benchmark.h"
#include "pipelines/benchmarks/scene_benchmark.h"
#include "pipelines/datagen/occlusion_sweep.h"
#include "pipelines/datagen/scene_generator.h"
#include "pipelines/benchmarks/render_benchmark.h"
#include "pipelines/datagen/turntable.h"
#include "pipelines/benchmarks/load_benchmark.h"
#include "pipelines/evaluate/evaluate.h"
#include "pipelines/inspect/mesh_info.h"
#include "pipelines/inspect/preview.h"
#include "pipelines/benchmarks/recognize_benchmark.h"
#include "pipelines/recognize/compare.h"
#include "pipelines/recognize/recognize.h"
#include "pipelines/recognize/train.h"
#include "pipelines/suites/run_suite.h"
#include "pipelines/recognize/vocab.h"
#include "pipelines/version.h"

namespace {

using posebench::InputError;

int Fail(int code, const std::string& message) {
  std::string line = message;
  for (char& c : line)
    if (c == '\n' || c == '\r') c = ' ';
  std::cerr << "posebench: error: " << line << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  // The recognizer builds and drops hypothesis mixtures of tens of MB per object and scene. With
  // glibc's defaults each is a fresh mmap, and its page faults (costly in a VM) made a recognition
  // call vary between 70 and 400 ms. Keeping freed memory in the heap makes it the former.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  CLI::App app{"posebench: test 6-DoF object recognizers on synthetic RGB-D data", "posebench"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] { return posebench::tools::VersionText(); },
                       "print the version and the library versions, then exit");
  std::function<int()> run;

  // mesh-info
  posebench::tools::MeshInfoOptions mesh_info;
  auto* mesh_info_cmd = app.add_subcommand("mesh-info", "describe mesh files (counts, textures, bbox, diameter)");
  mesh_info_cmd->add_option("files", mesh_info.files, "mesh files (glTF, GLB, OBJ, PLY, DAE, STL, FBX, ...)")->required();
  mesh_info_cmd->add_option("--scale", mesh_info.scale, "meters per source unit (default 1)");
  mesh_info_cmd->add_flag("--json", mesh_info.json, "print JSON instead of text");
  mesh_info_cmd->callback([&] { run = [&] { return posebench::tools::RunMeshInfo(mesh_info, std::cout); }; });

  // make-objects
  posebench::sim::MakeObjectsOptions make_objects;
  auto* make_objects_cmd = app.add_subcommand("make-objects", "write a procedural set of textured household objects (.glb + objects.json)");
  make_objects_cmd->add_option("--count", make_objects.count, "number of objects (default 10)");
  make_objects_cmd->add_option("--seed", make_objects.seed, "seed of the set; object i depends only on (seed, i) (default 0)");
  make_objects_cmd->add_option("--out", make_objects.out_dir, "output folder (created; must be empty unless --overwrite)")->required();
  make_objects_cmd->add_option("--texture-size", make_objects.texture_size_px, "longer side of each texture, pixels (default 1024)");
  make_objects_cmd->add_flag("--overwrite", make_objects.overwrite, "replace objects.json and obj_*.glb in a non-empty folder");
  make_objects_cmd->callback([&] {
    run = [&] {
      const auto specs = posebench::sim::MakeObjects(make_objects);
      for (const auto& spec : specs)
        std::cout << spec.file << "  " << spec.size_m.x() * 100 << " x " << spec.size_m.y() * 100
                  << " x " << spec.size_m.z() * 100 << " cm  " << spec.triangle_count << " triangles\n";
      std::cout << "wrote " << specs.size() << " objects and objects.json to " << make_objects.out_dir.string() << "\n";
      return 0;
    };
  });

  // turntable and render: shared camera flags; cx, cy default to the image center.
  std::string command_line;
  for (int i = 0; i < argc; ++i) command_line.append(i ? " " : "").append(argv[i]);
  struct CameraFlags {
    int width_px = 640, height_px = 480;
    double fx = 525, fy = 525, cx = std::nan(""), cy = std::nan("");
    posebench::CameraIntrinsics Intrinsics() const {
      posebench::CameraIntrinsics k{fx, fy, cx, cy, width_px, height_px};
      if (std::isnan(k.cx)) k.cx = (width_px - 1) / 2.0;
      if (std::isnan(k.cy)) k.cy = (height_px - 1) / 2.0;
      return k;
    }
  };
  auto add_camera_flags = [](CLI::App* cmd, CameraFlags& flags) {
    cmd->add_option("--width", flags.width_px, "image width, pixels (default 640)");
    cmd->add_option("--height", flags.height_px, "image height, pixels (default 480)");
    cmd->add_option("--fx", flags.fx, "focal length x, pixels (default 525)");
    cmd->add_option("--fy", flags.fy, "focal length y, pixels (default 525)");
    cmd->add_option("--cx", flags.cx, "principal point x, pixels (default (width-1)/2)");
    cmd->add_option("--cy", flags.cy, "principal point y, pixels (default (height-1)/2)");
  };

  // preview
  posebench::tools::PreviewOptions preview;
  auto* preview_cmd = app.add_subcommand("preview", "one PNG of a dataset frame: RGB, depth and visible masks side by side");
  preview_cmd->add_option("--data", preview.data_dir, "BOP dataset root")->required();
  preview_cmd->add_option("--split", preview.split, "split folder (default test)");
  preview_cmd->add_option("--scene", preview.scene_id, "scene id (default: the first)");
  preview_cmd->add_option("--im", preview.im_id, "image id (default: the first)");
  preview_cmd->add_option("--out", preview.out_png, "output PNG")->required();
  preview_cmd->callback([&] { run = [&] { return posebench::tools::RunPreview(preview, std::cout); }; });

  // make-scene
  posebench::sim::MakeSceneOptions make_scene;
  make_scene.out = "scene.json";
  auto* make_scene_cmd = app.add_subcommand("make-scene", "write a scene file (for posebench scene) from your own mesh files");
  make_scene_cmd->add_option("--mesh", make_scene.meshes, "mesh file (repeat for several)")->required();
  make_scene_cmd->add_option("--count", make_scene.count, "total objects, spread over the meshes (default: one per mesh)");
  make_scene_cmd->add_flag("--bin", make_scene.bin, "drop into a bin sized to hold them");
  make_scene_cmd->add_option("--density", make_scene.density_kg_m3, "kg/m^3 for the masses (default 400)");
  make_scene_cmd->add_option("--scale", make_scene.scale, "meters per mesh unit (default 1)");
  make_scene_cmd->add_option("--out", make_scene.out, "scene file to write (default scene.json)");
  make_scene_cmd->add_flag("--overwrite", make_scene.overwrite, "replace an existing file");
  make_scene_cmd->callback([&] { run = [&] { posebench::sim::MakeScene(make_scene, &std::cout); return 0; }; });

  // occlusion
  posebench::sim::OcclusionSweepOptions occlusion;
  auto* occlusion_cmd = app.add_subcommand("occlusion", "frames in which a target is hidden by controlled amounts: every 10 % bin of visib_fract");
  occlusion_cmd->add_option("--config", occlusion.config_path, "scene file (its objects are the target and the occluders)")->required();
  occlusion_cmd->add_option("--target", occlusion.target, "object to hide (default: the scene file's \"target\")");
  occlusion_cmd->add_option("--out", occlusion.out_dir, "output BOP dataset folder")->required();
  occlusion_cmd->add_option("--per-bin", occlusion.per_bin, "frames per 10 % visib_fract bin (default 10)");
  occlusion_cmd->add_option("--max-candidates", occlusion.max_candidates, "give up after rendering this many frames (default 4000)");
  occlusion_cmd->add_option("--threads", occlusion.threads, "renderer threads, 0 = one per core");
  occlusion_cmd->add_flag("--overwrite", occlusion.overwrite, "replace a non-empty output folder");
  occlusion_cmd->add_flag("--quiet", occlusion.quiet, "no progress bar");
  occlusion_cmd->callback([&] {
    run = [&] { return posebench::sim::RunOcclusionSweep(occlusion, &std::cout).complete ? 0 : 1; };
  });

  // scene
  posebench::sim::SceneGenerationOptions scene;
  std::string scene_shard = "0/1";
  std::uint64_t scene_seed = 0;
  auto* scene_cmd = app.add_subcommand("scene", "settle cluttered arrangements of a scene file with Bullet and render them into a BOP test split");
  scene_cmd->add_option("--config", scene.config_path, "scene file (see scenes/README.md)")->required();
  scene_cmd->add_option("--out", scene.out_dir, "output BOP dataset folder")->required();
  scene_cmd->add_option("--scenes", scene.scenes, "arrangements to generate, scene ids 0..N-1 (default 1)");
  auto* scene_seed_opt = scene_cmd->add_option("--seed", scene_seed, "seed (default: the scene file's); arrangement i depends only on (seed, i)");
  scene_cmd->add_option("--shard", scene_shard, "I/K: write only arrangements i with i % K == I (default 0/1)");
  scene_cmd->add_option("--threads", scene.threads, "renderer threads, 0 = one per core; output is the same for any value");
  scene_cmd->add_flag("--overwrite", scene.overwrite, "replace a dataset of other settings in --out");
  scene_cmd->add_flag("--quiet", scene.quiet, "no progress bar");
  scene_cmd->callback([&] {
    run = [&] {
      posebench::sim::ParseShard(scene_shard, scene);
      if (*scene_seed_opt) scene.seed = scene_seed;
      posebench::sim::GenerateScenes(scene, &std::cout);
      return 0;
    };
  });

  // turntable
  posebench::sim::TurntableOptions turntable;
  CameraFlags turntable_camera;
  auto* turntable_cmd = app.add_subcommand("turntable", "record each object on a turntable: one labeled BOP sequence per object and camera elevation");
  turntable_cmd->add_option("--mesh", turntable.mesh_paths, "mesh file (repeat for several objects)")->required();
  turntable_cmd->add_option("--out", turntable.out_dir, "output BOP dataset folder (must be empty unless --overwrite or --resume)")->required();
  turntable_cmd->add_option("--scale", turntable.mesh_scale, "meters per mesh unit (default 1)");
  turntable_cmd->add_option("--elevations", turntable.elevations_deg, "camera elevations, degrees in (0, 90) (default 30,45,60)")->delimiter(',');
  turntable_cmd->add_option("--placements", turntable.placements, "how objects lie on the turntable: upright, side (turned 90 deg about the mesh's x axis); one set of sequences each (default upright)")->delimiter(',');
  turntable_cmd->add_option("--distance", turntable.distance_m, "camera to turntable center, meters (default 0.8)");
  turntable_cmd->add_option("--frames-per-rev", turntable.frames_per_rev, "frames per revolution (default 72)");
  turntable_cmd->add_option("--start-angle", turntable.start_angle_deg, "turntable angle of the first frame, degrees (default 0)");
  turntable_cmd->add_option("--sensor", turntable.sensor, "sensor profile: kinect_v1 or ideal (default kinect_v1)");
  turntable_cmd->add_option("--seed", turntable.seed, "seed of every random draw (default 0)");
  turntable_cmd->add_option("--background", turntable.background, "none, wall or clutter (default none)");
  turntable_cmd->add_option("--pose-noise-trans-m", turntable.pose_noise_trans_m, "perturbed trajectory: translation drift after one revolution, m (default 0)");
  turntable_cmd->add_option("--pose-noise-rot-deg", turntable.pose_noise_rot_deg, "perturbed trajectory: rotation drift after one revolution, deg (default 0)");
  turntable_cmd->add_option("--split", turntable.split, "BOP split folder (default train)");
  turntable_cmd->add_option("--threads", turntable.threads, "renderer threads, 0 = one per core; output is the same for any value");
  turntable_cmd->add_option("--max-frames", turntable.max_frames, "stop after this many frames (for testing --resume)");
  turntable_cmd->add_flag("--write-clouds", turntable.write_clouds, "also write cloud/{im_id}.pcd (XYZRGB + normals, camera frame)");
  turntable_cmd->add_flag("--overwrite", turntable.overwrite, "replace our files in a non-empty output folder");
  turntable_cmd->add_flag("--resume", turntable.resume, "continue an interrupted run with the same settings");
  turntable_cmd->add_flag("--quiet", turntable.quiet, "no progress bar");
  add_camera_flags(turntable_cmd, turntable_camera);
  turntable_cmd->callback([&] {
    run = [&] {
      turntable.intrinsics = turntable_camera.Intrinsics();
      turntable.command_line = command_line;
      turntable.generator_version = posebench::tools::VersionText().substr(0, posebench::tools::VersionText().find('\n'));
      posebench::sim::RunTurntable(turntable, &std::cout);
      return 0;
    };
  });

  // render
  posebench::sim::RenderFrameOptions render_frame;
  CameraFlags render_camera;
  std::string cam_from_object_text;
  auto* render_cmd = app.add_subcommand("render", "render one frame of one mesh as a one-scene BOP dataset");
  render_cmd->add_option("--mesh", render_frame.mesh_path, "mesh file")->required();
  render_cmd->add_option("--cam-from-object", cam_from_object_text, "camera pose \"tx ty tz rx ry rz\": meters, rotation vector in degrees")->required();
  render_cmd->add_option("--out", render_frame.out_dir, "output BOP dataset folder (must be empty unless --overwrite)")->required();
  render_cmd->add_option("--scale", render_frame.mesh_scale, "meters per mesh unit (default 1)");
  render_cmd->add_option("--sensor", render_frame.sensor, "sensor profile: kinect_v1 or ideal (default kinect_v1)");
  render_cmd->add_option("--seed", render_frame.seed, "noise seed (default 0)");
  render_cmd->add_option("--threads", render_frame.threads, "renderer threads, 0 = one per core");
  render_cmd->add_flag("--write-clouds", render_frame.write_clouds, "also write the PCD point cloud");
  render_cmd->add_flag("--overwrite", render_frame.overwrite, "replace our files in a non-empty output folder");
  add_camera_flags(render_cmd, render_camera);
  render_cmd->callback([&] {
    run = [&] {
      render_frame.intrinsics = render_camera.Intrinsics();
      render_frame.cam_from_object = posebench::sim::ParseCamFromObject(cam_from_object_text);
      render_frame.command_line = command_line;
      posebench::sim::RenderSingleFrame(render_frame, &std::cout);
      return 0;
    };
  });

  // vocab
  posebench::tools::VocabOptions vocab;
  auto* vocab_cmd = app.add_subcommand("vocab", "build a visual vocabulary (k-means over SIFT descriptors) from image folders");
  vocab_cmd->add_option("--images", vocab.image_dirs, "folders of PNG/JPEG images (recursively; repeat or list several)")->required();
  vocab_cmd->add_option("--words", vocab.words, "number of words (default 200)");
  vocab_cmd->add_option("--max-descriptors", vocab.max_descriptors, "descriptors sampled for k-means (default 100000)");
  vocab_cmd->add_option("--seed", vocab.seed, "seed of the sampling and of k-means (default 0)");
  vocab_cmd->add_option("--out", vocab.out, "vocabulary file to write")->required();
  vocab_cmd->add_flag("--overwrite", vocab.overwrite, "replace an existing file");
  vocab_cmd->callback([&] { run = [&] { posebench::tools::RunVocab(vocab, &std::cout); return 0; }; });

  // train
  posebench::tools::TrainOptions train;
  auto* train_cmd = app.add_subcommand("train", "train one MoG model per object from turntable sequences (BOP dataset)");
  train_cmd->add_option("--data", train.data_dir, "BOP dataset written by posebench turntable")->required();
  train_cmd->add_option("--out", train.out_dir, "models folder to write (must be empty unless --overwrite)")->required();
  train_cmd->add_option("--method", train.method, "mog6d (seed 000) or mopg (seed 001, default)");
  train_cmd->add_option("--vocabulary", train.vocabulary, "vocabulary file (default: the shipped one)");
  train_cmd->add_option("--split", train.split, "split of the training sequences (default train)");
  train_cmd->add_flag("--use-noisy-poses", train.use_noisy_poses, "camera poses from the perturbed trajectory in posebench.json");
  train_cmd->add_option("--word-ratio", train.word_ratio, "vote only when the nearest word is at most this times the second's distance (default 0.8: 20 % closer)");
  train_cmd->add_option("--sift-contrast", train.sift_contrast_threshold, "SIFT contrast threshold (default 0.04)");
  train_cmd->add_option("--min-votes", train.min_votes, "drop model components of fewer votes (default 1: keep all)");
  train_cmd->add_option("--calibration-every", train.calibration_every, "hold out one frame in N to calibrate the thresholds (default 9)");
  train_cmd->add_option("--calibration-views", train.calibration_views, "held-out frames per calibration scene (default 4)");
  train_cmd->add_option("--objects", train.obj_ids, "obj_ids to train (default all)")->delimiter(',');
  train_cmd->add_option("--threads", train.threads, "threads, 0 = one per core; output is the same for any value");
  train_cmd->add_flag("--overwrite", train.overwrite, "replace the models in a non-empty folder");
  train_cmd->add_flag("--quiet", train.quiet, "no progress bar");
  train_cmd->callback([&] { run = [&] { posebench::tools::RunTrain(train, &std::cout); return 0; }; });

  // recognize
  posebench::tools::RecognizeOptions recognize;
  auto* recognize_cmd = app.add_subcommand("recognize", "detect and localize the trained objects in every scene of a BOP dataset (BOP results CSV)");
  recognize_cmd->add_option("--models", recognize.models_dir, "models folder from posebench train")->required();
  recognize_cmd->add_option("--data", recognize.data_dir, "BOP dataset")->required();
  recognize_cmd->add_option("--out", recognize.out_csv, "results CSV to write (BOP format)")->required();
  recognize_cmd->add_option("--split", recognize.split, "split (default test)");
  recognize_cmd->add_option("--recognize-every", recognize.recognize_every, "0: once per scene, after its last frame, detections reported in every image (default); N: online, after every N frames");
  recognize_cmd->add_flag("--single-frame", recognize.single_frame, "every frame its own scene (no camera poses needed)");
  recognize_cmd->add_option("--scenes", recognize.scene_ids, "scene ids (default all)")->delimiter(',');
  recognize_cmd->add_option("--max-hypotheses", recognize.max_hypotheses, "hypotheses kept per model after the correlation (default 10000)");
  recognize_cmd->add_option("--min-score", recognize.min_score, "report modes scoring at least this times the calibrated threshold (default 1)");
  recognize_cmd->add_option("--objects", recognize.obj_ids, "obj_ids of the models to use (default all)")->delimiter(',');
  recognize_cmd->add_option("--threads", recognize.threads, "threads, 0 = one per core");
  recognize_cmd->add_flag("--quiet", recognize.quiet, "no progress bar");
  recognize_cmd->callback([&] { run = [&] { posebench::tools::RunRecognize(recognize, &std::cout); return 0; }; });

  // compare-models
  posebench::tools::CompareModelsOptions compare;
  auto* compare_cmd = app.add_subcommand("compare-models", "seed 000's instance recognition protocol: evaluation models of second sequences against every trained model");
  compare_cmd->add_option("--models", compare.models_dir, "models folder trained on the first sequences")->required();
  compare_cmd->add_option("--data", compare.data_dir, "turntable dataset of second sequences (another --seed and --start-angle)")->required();
  compare_cmd->add_option("--split", compare.split, "split (default train)");
  compare_cmd->add_option("--every", compare.every, "one frame in N builds an evaluation model (default 5)");
  compare_cmd->add_option("--seed", compare.seed, "seed of the random rigid transforms (default 0)");
  compare_cmd->add_option("--max-translation", compare.max_translation_m, "their translation range, m (default 0.5)");
  compare_cmd->add_option("--json", compare.out_json, "also write the figures as JSON");
  compare_cmd->add_option("--max-hypotheses", compare.max_hypotheses, "hypotheses kept per model after the correlation (default 10000)");
  compare_cmd->add_option("--threads", compare.threads, "threads, 0 = one per core");
  compare_cmd->add_flag("--quiet", compare.quiet, "no progress bar");
  compare_cmd->callback([&] { run = [&] { posebench::tools::RunCompareModels(compare, std::cout); return 0; }; });

  // evaluate
  posebench::tools::EvaluateOptions evaluate;
  bool evaluate_no_vsd = false;
  auto* evaluate_cmd = app.add_subcommand("evaluate", "score a BOP results CSV against a dataset's ground truth: summary table, metrics.json, PNG plots, report.html");
  evaluate_cmd->add_option("--data", evaluate.data_dir, "BOP dataset root")->required();
  evaluate_cmd->add_option("--results", evaluate.results_csv, "BOP results CSV (scene_id,im_id,obj_id,score,R,t,time)")->required();
  evaluate_cmd->add_option("--out", evaluate.out_dir, "report folder (created)")->required();
  evaluate_cmd->add_option("--split", evaluate.split, "split folder (default test)");
  evaluate_cmd->add_option("--overlays", evaluate.overlay_images, "frames with overlays in report.html (default 6)");
  evaluate_cmd->add_flag("--no-vsd", evaluate_no_vsd, "skip VSD (no renders); AR is then the mean of MSSD and MSPD");
  evaluate_cmd->add_option("--threads", evaluate.threads, "render threads, 0 = one per core; output is the same for any value");
  evaluate_cmd->add_flag("--quiet", evaluate.quiet, "no progress bar");
  evaluate_cmd->callback([&] {
    run = [&] {
      evaluate.vsd = !evaluate_no_vsd;
      posebench::tools::RunEvaluate(evaluate, std::cout);
      return 0;
    };
  });

  // run
  posebench::tools::RunSuiteOptions suite_run;
  auto* run_cmd = app.add_subcommand("run", "the whole pipeline from a suite file (turntables, train, test scenes, recognize, evaluate) and its pass/fail gate: exit 1 when a threshold fails");
  run_cmd->add_option("suite", suite_run.suite_path, "suite file (JSON, see scenes/SUITES.md)")->required();
  run_cmd->add_option("--work", suite_run.work_dir, "work folder of the stages (default ./work/<suite file stem>)");
  run_cmd->add_option("--threads", suite_run.threads, "threads of every stage, 0 = one per core");
  run_cmd->add_flag("--quiet", suite_run.quiet, "no progress bars or stage logs (stage lines and the table stay)");
  run_cmd->add_flag("--force", suite_run.force, "redo every stage even when its inputs have not changed");
  run_cmd->callback([&] { run = [&] { return posebench::tools::RunSuite(suite_run, std::cout).all_passed ? 0 : 1; }; });

  // bench
  auto* bench_cmd = app.add_subcommand("bench", "benchmarks that print figures and ratios");
  bench_cmd->require_subcommand(1);
  posebench::tools::LoadBenchmarkOptions bench_load;
  auto* bench_load_cmd = bench_cmd->add_subcommand("load", "time LoadMesh on a large mesh in several formats");
  bench_load_cmd->add_option("--triangles", bench_load.triangles, "triangles of the generated mesh (default 1000000)");
  bench_load_cmd->add_option("--repetitions", bench_load.repetitions, "loads per format; the median is printed (default 3)");
  bench_load_cmd->callback([&] { run = [&] { return posebench::tools::RunLoadBenchmark(bench_load, std::cout); }; });
  posebench::sim::RenderBenchmarkOptions bench_render;
  auto* bench_render_cmd = bench_cmd->add_subcommand("render", "full sensor frame vs a bare depth-only packet pass over a ~200k-triangle scene");
  bench_render_cmd->add_option("--width", bench_render.width_px, "image width, pixels (default 640)");
  bench_render_cmd->add_option("--height", bench_render.height_px, "image height, pixels (default 480)");
  bench_render_cmd->add_option("--triangles", bench_render.target_triangles, "scene size (default 200000)");
  bench_render_cmd->add_option("--frames", bench_render.frames, "timed frames per pass (default 40)");
  bench_render_cmd->add_option("--threads", bench_render.threads, "render threads, 0 = one per core");
  bench_render_cmd->callback([&] { run = [&] { return posebench::sim::RunRenderBenchmark(bench_render, std::cout); }; });
  posebench::sim::SettleBenchmarkOptions bench_settle;
  auto* bench_settle_cmd = bench_cmd->add_subcommand("settle", "CPU time to settle 20 objects with Bullet, over several seeds");
  bench_settle_cmd->add_option("--objects", bench_settle.object_count, "objects per scene (default 20)");
  bench_settle_cmd->add_option("--seeds", bench_settle.seed_count, "scenes (seeds) to time per drop mode (default 9)");
  bench_settle_cmd->add_option("--drop", bench_settle.drop, "one-after-another, all-at-once or both (default)");
  bench_settle_cmd->add_flag("--random-orientation", bench_settle.random_orientation, "drop with random rotations instead of upright");
  bench_settle_cmd->callback([&] { run = [&] { return posebench::sim::RunSettleBenchmark(bench_settle, std::cout); }; });

  posebench::sim::SceneBenchmarkOptions bench_scene;
  auto* bench_scene_cmd = bench_cmd->add_subcommand("scene", "frames/s of posebench scene on 10 objects x 8 cameras, against one thread");
  bench_scene_cmd->add_option("--config", bench_scene.config_path, "scene file to time instead of the built-in one");
  bench_scene_cmd->add_option("--scenes", bench_scene.scenes, "arrangements per run (default 5)");
  bench_scene_cmd->add_option("--threads", bench_scene.threads, "threads of the timed run, 0 = one per core");
  bench_scene_cmd->callback([&] { run = [&] { return posebench::sim::RunSceneBenchmark(bench_scene, std::cout); }; });

  posebench::tools::RecognizeBenchmarkOptions bench_recognize;
  auto* bench_recognize_cmd = bench_cmd->add_subcommand("recognize", "one Recognize call on each scene model of a dataset, against every model and against the first 10");
  bench_recognize_cmd->add_option("--models", bench_recognize.models_dir, "models folder from posebench train")->required();
  bench_recognize_cmd->add_option("--data", bench_recognize.data_dir, "BOP dataset with camera poses")->required();
  bench_recognize_cmd->add_option("--split", bench_recognize.split, "split (default test)");
  bench_recognize_cmd->add_option("--subset", bench_recognize.subset, "models of the baseline, the first by obj_id (default 10)");
  bench_recognize_cmd->add_option("--repeats", bench_recognize.repeats, "rounds over the scenes; medians are printed (default 5)");
  bench_recognize_cmd->add_option("--threads", bench_recognize.threads, "threads, 0 = one per core");
  bench_recognize_cmd->callback([&] { run = [&] { return posebench::tools::RunRecognizeBenchmark(bench_recognize, std::cout); }; });

  // CLI11 would report a mistyped subcommand as "a subcommand is required"; say what is wrong.
  const auto known = app.get_subcommands(
      [&](CLI::App* sub) { return argc > 1 && sub->check_name(argv[1]); });
  if (argc > 1 && argv[1][0] != '-' && known.empty())
    return Fail(2, std::string("unknown subcommand '") + argv[1] + "' (see posebench --help)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Fail(2, e.what());
  }
  try {
    return run ? run() : 0;
  } catch (const InputError& e) {
    return Fail(2, e.what());
  } catch (const posebench::CheckError& e) {
    return Fail(1, std::string("internal error: ") + e.what());
  } catch (const std::exception& e) {
    return Fail(1, e.what());
  }
}
