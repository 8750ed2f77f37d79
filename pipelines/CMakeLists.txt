# posebench::pipelines: the jobs, each a typed function with an options struct that the CLI
# (tools/), the tests and later the Python module call alike. Uses everything below it: core/,
# sim/, recognizer/, eval/.
#   datagen/     turntable, single-frame render, settled scenes, occlusion sweep, make-scene,
#                make-objects
#   recognize/   train, recognize, compare-models, vocab (and dataset_frames: what they share)
#   evaluate/    posebench evaluate (metrics.json, plots, overlays, report.html)
#   suites/      posebench run SUITE.json (suite_file: reading it) and its pass/fail gate
#   benchmarks/  posebench bench load|render|settle|scene|recognize|ppf|liu
#   inspect/     mesh-info, preview
posebench_add_library(pipelines
  SOURCES
    version.cc
    datagen/bop_frames.cc
    datagen/environment.cc
    datagen/turntable.cc
    datagen/render_frame.cc
    datagen/live_world.cc
    datagen/scene_generator.cc
    datagen/scene_source.cc
    datagen/symmetries.cc
    datagen/occlusion_sweep.cc
    datagen/make_scene.cc
    datagen/make_objects.cc
    recognize/dataset_frames.cc
    recognize/train.cc
    recognize/train_tang.cc
    recognize/train_liu.cc
    recognize/recognize.cc
    recognize/methods.cc
    recognize/fit_calibration.cc
    recognize/external.cc
    recognize/compare.cc
    recognize/vocab.cc
    evaluate/evaluate.cc
    evaluate/score_poses.cc
    suites/suite_file.cc
    suites/run_suite.cc
    suites/verdict_page.cc
    benchmarks/load_benchmark.cc
    benchmarks/render_benchmark.cc
    benchmarks/settle_benchmark.cc
    benchmarks/scene_benchmark.cc
    benchmarks/recognize_benchmark.cc
    benchmarks/ppf_benchmark.cc
    benchmarks/liu_benchmark.cc
    inspect/mesh_info.cc
    inspect/preview.cc
  PUBLIC_LIBS
    posebench::core
    posebench::core_io
    posebench::core_bop
    posebench::sim
    posebench::recognizer
    posebench::recognizer_ppf
    posebench::recognizer_tang
    posebench::recognizer_liu
    posebench::eval
  PRIVATE_LIBS
    nlohmann_json::nlohmann_json
    posebench_assimp
    opencv_core
    opencv_imgproc
    opencv_imgcodecs
    opencv_surface_matching
    Threads::Threads
)
# Build facts go only into the two sources that print or use them.
set_property(SOURCE version.cc APPEND PROPERTY COMPILE_DEFINITIONS
  POSEBENCH_VERSION="${PROJECT_VERSION}"
  POSEBENCH_EMBREE_VERSION="${embree_VERSION}"
  POSEBENCH_PCL_VERSION="${PCL_VERSION}")
set_property(SOURCE recognize/dataset_frames.cc APPEND PROPERTY COMPILE_DEFINITIONS
  POSEBENCH_DEFAULT_VOCABULARY="${PROJECT_SOURCE_DIR}/recognizer/data/vocabulary_200.pbvocab")

posebench_add_test(pipelines/fit_calibration_test SOURCES recognize/fit_calibration_test.cc
  LIBS posebench::pipelines)
posebench_add_test(pipelines/turntable_test SOURCES datagen/turntable_test.cc
  LIBS posebench::pipelines opencv_imgproc)
# PCL reads the clouds --write-clouds writes (only this test links pcl_io; see the note in
# recognizer/features/CMakeLists.txt on why PCL libraries are found with find_library).
find_library(POSEBENCH_PCL_IO_LIBRARY pcl_io REQUIRED)
posebench_add_test(pipelines/pcd_pcl_test SOURCES datagen/pcd_pcl_test.cc
  LIBS posebench::pipelines pcl_common ${POSEBENCH_PCL_IO_LIBRARY})
posebench_add_test(pipelines/environment_test SOURCES datagen/environment_test.cc
  LIBS posebench::pipelines opencv_imgcodecs)
posebench_add_test(pipelines/scene_generator_test SOURCES datagen/scene_generator_test.cc
  LIBS posebench::pipelines)
posebench_add_test(pipelines/make_scene_test SOURCES datagen/make_scene_test.cc
  LIBS posebench::pipelines)
posebench_add_test(pipelines/make_objects_test SOURCES datagen/make_objects_test.cc
  LIBS posebench::pipelines opencv_features2d opencv_imgproc nlohmann_json::nlohmann_json)
posebench_add_test(pipelines/occlusion_sweep_test SOURCES datagen/occlusion_sweep_test.cc
  LIBS posebench::pipelines)
posebench_add_test(pipelines/symmetries_test SOURCES datagen/symmetries_test.cc
  LIBS posebench::pipelines)
posebench_add_test(pipelines/render_benchmark_test SOURCES benchmarks/render_benchmark_test.cc
  LIBS posebench::pipelines)
posebench_add_test(pipelines/scene_benchmark_test SOURCES benchmarks/scene_benchmark_test.cc
  LIBS posebench::pipelines)
