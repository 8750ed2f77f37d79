// posebench bench load|render|settle|scene|recognize|ppf.

#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "pipelines/benchmarks/liu_benchmark.h"
#include "pipelines/benchmarks/load_benchmark.h"
#include "pipelines/benchmarks/ppf_benchmark.h"
#include "pipelines/benchmarks/recognize_benchmark.h"
#include "pipelines/benchmarks/render_benchmark.h"
#include "pipelines/benchmarks/scene_benchmark.h"
#include "pipelines/benchmarks/settle_benchmark.h"
#include "tools/flags.h"

namespace posebench::cli {

void AddBenchCommand(CLI::App& app, Run& run) {
  auto* bench_cmd = app.add_subcommand("bench", "benchmarks that print figures and ratios");
  bench_cmd->require_subcommand(1);
  const auto bench_load = std::make_shared<posebench::pipelines::LoadBenchmarkOptions>();
  auto* bench_load_cmd =
      bench_cmd->add_subcommand("load", "time LoadMesh on a large mesh in several formats");
  bench_load_cmd->add_option("--triangles", bench_load->triangles,
                             "triangles of the generated mesh (default 1000000)");
  bench_load_cmd->add_option("--repetitions", bench_load->repetitions,
                             "loads per format; the median is printed (default 3)");
  bench_load_cmd->callback([&run, bench_load] {
    run = [bench_load] { return posebench::pipelines::RunLoadBenchmark(*bench_load, std::cout); };
  });
  const auto bench_render = std::make_shared<posebench::pipelines::RenderBenchmarkOptions>();
  auto* bench_render_cmd = bench_cmd->add_subcommand(
      "render", "full sensor frame vs a bare depth-only packet pass over a ~200k-triangle scene");
  bench_render_cmd->add_option("--width", bench_render->width_px,
                               "image width, pixels (default 640)");
  bench_render_cmd->add_option("--height", bench_render->height_px,
                               "image height, pixels (default 480)");
  bench_render_cmd->add_option("--triangles", bench_render->target_triangles,
                               "scene size (default 200000)");
  bench_render_cmd->add_option("--frames", bench_render->frames,
                               "timed frames per pass (default 40)");
  bench_render_cmd->add_option("--threads", bench_render->threads,
                               "render threads, 0 = one per core");
  bench_render_cmd->callback([&run, bench_render] {
    run = [bench_render] {
      return posebench::pipelines::RunRenderBenchmark(*bench_render, std::cout);
    };
  });
  const auto bench_settle = std::make_shared<posebench::pipelines::SettleBenchmarkOptions>();
  auto* bench_settle_cmd = bench_cmd->add_subcommand(
      "settle", "CPU time to settle 20 objects with Bullet, over several seeds");
  bench_settle_cmd->add_option("--objects", bench_settle->object_count,
                               "objects per scene (default 20)");
  bench_settle_cmd->add_option("--seeds", bench_settle->seed_count,
                               "scenes (seeds) to time per drop mode (default 9)");
  bench_settle_cmd->add_option("--drop", bench_settle->drop,
                               "one-after-another, all-at-once or both (default)");
  bench_settle_cmd->add_flag("--random-orientation", bench_settle->random_orientation,
                             "drop with random rotations instead of upright");
  bench_settle_cmd->callback([&run, bench_settle] {
    run = [bench_settle] {
      return posebench::pipelines::RunSettleBenchmark(*bench_settle, std::cout);
    };
  });

  const auto bench_scene = std::make_shared<posebench::pipelines::SceneBenchmarkOptions>();
  auto* bench_scene_cmd = bench_cmd->add_subcommand(
      "scene", "frames/s of posebench scene on 10 objects x 8 cameras, against one thread");
  bench_scene_cmd->add_option("--config", bench_scene->config_path,
                              "scene file to time instead of the built-in one");
  bench_scene_cmd->add_option("--scenes", bench_scene->scenes, "arrangements per run (default 5)");
  bench_scene_cmd->add_option("--threads", bench_scene->threads,
                              "threads of the timed run, 0 = one per core");
  bench_scene_cmd->callback([&run, bench_scene] {
    run = [bench_scene] {
      return posebench::pipelines::RunSceneBenchmark(*bench_scene, std::cout);
    };
  });

  const auto bench_recognize = std::make_shared<posebench::pipelines::RecognizeBenchmarkOptions>();
  auto* bench_recognize_cmd =
      bench_cmd->add_subcommand("recognize",
                                "one Recognize call on each scene model of a dataset, against "
                                "every model and against the first 10");
  bench_recognize_cmd
      ->add_option("--models", bench_recognize->models_dir, "models folder from posebench train")
      ->required();
  bench_recognize_cmd
      ->add_option("--data", bench_recognize->data_dir, "BOP dataset with camera poses")
      ->required();
  bench_recognize_cmd->add_option("--split", bench_recognize->split, "split (default test)");
  bench_recognize_cmd->add_option("--subset", bench_recognize->subset,
                                  "models of the baseline, the first by obj_id (default 10)");
  bench_recognize_cmd->add_option("--repeats", bench_recognize->repeats,
                                  "rounds over the scenes; medians are printed (default 5)");
  bench_recognize_cmd->add_option("--threads", bench_recognize->threads,
                                  "threads, 0 = one per core");
  bench_recognize_cmd->callback([&run, bench_recognize] {
    run = [bench_recognize] {
      return posebench::pipelines::RunRecognizeBenchmark(*bench_recognize, std::cout);
    };
  });

  const auto bench_liu = std::make_shared<posebench::pipelines::LiuBenchmarkOptions>();
  auto* bench_liu_cmd = bench_cmd->add_subcommand(
      "liu",
      "seed 003's recognition time stage by stage on single frames, beside the paper's Tab. 5 "
      "(774.5 ms a frame)");
  bench_liu_cmd->add_option("--models", bench_liu->models_dir, "liu models folder")->required();
  bench_liu_cmd->add_option("--data", bench_liu->data_dir, "BOP dataset with depth")->required();
  bench_liu_cmd->add_option("--split", bench_liu->split, "split (default test)");
  bench_liu_cmd->add_option("--frames", bench_liu->frames,
                            "frames, spread evenly over the split (default 8)");
  bench_liu_cmd->add_option("--threads", bench_liu->threads, "threads, 0 = one per core");
  bench_liu_cmd->callback([&run, bench_liu] {
    run = [bench_liu] { return posebench::pipelines::RunLiuBenchmark(*bench_liu, std::cout); };
  });

  const auto bench_ppf = std::make_shared<posebench::pipelines::PpfBenchmarkOptions>();
  auto* bench_ppf_cmd = bench_cmd->add_subcommand(
      "ppf",
      "our point-pair-feature recognizer beside OpenCV's on the same single frames (the objects "
      "of each frame known): recall, precision, seconds per frame and their ratio");
  bench_ppf_cmd->add_option("--data", bench_ppf->data_dir, "BOP dataset with models/ and depth")
      ->required();
  bench_ppf_cmd->add_option("--split", bench_ppf->split, "split (default test)");
  bench_ppf_cmd->add_option("--frames", bench_ppf->frames,
                            "frames, spread evenly over the split (default 4; OpenCV's detector "
                            "takes about a minute per 640 x 480 frame)");
  bench_ppf_cmd->add_flag("!--no-opencv", bench_ppf->opencv, "ours only");
  bench_ppf_cmd->add_option("--min-visib", bench_ppf->min_visib,
                            "instances less visible are not counted (default 0.1)");
  bench_ppf_cmd->add_option("--threads", bench_ppf->threads, "threads of ours, 0 = one per core");
  bench_ppf_cmd->callback([&run, bench_ppf] {
    run = [bench_ppf] { return posebench::pipelines::RunPpfBenchmark(*bench_ppf, std::cout); };
  });
}

}  // namespace posebench::cli
