# posebench::sim: the simulator. Embree and Bullet are linked PRIVATE and their headers are
# included in one .cc each (sensor/ray_caster.cc, physics/bullet_world.cc).
posebench_add_library(sim
  SOURCES
    # objects/: the procedural household object set (make-objects)
    objects/procedural_objects.cc
    # sensor/: the Embree ray caster, shading and noise models
    sensor/counter_rng.cc
    sensor/ray_caster.cc
    sensor/render_benchmark.cc
    sensor/sensor_model.cc
    sensor/shapes.cc
    # physics/: Bullet settling
    physics/bullet_world.cc
    physics/settle_benchmark.cc
    # rigs/: turntable, orbits, trajectories
    rigs/camera_rig.cc
    rigs/bop_frames.cc
    rigs/scene_generator.cc
    rigs/scene_benchmark.cc
    rigs/occlusion_sweep.cc
    # scene files (scenes/README.md)
    scene_file.cc
    make_scene.cc
    rigs/turntable.cc
  PUBLIC_LIBS
    posebench::core
  PRIVATE_LIBS
    embree
    PkgConfig::BULLET
    opencv_imgproc
    opencv_imgcodecs
    nlohmann_json::nlohmann_json
    Threads::Threads
)

# sensor/: the per-pixel loops vectorize only without errno from sqrt and without FP traps
# (neither changes a result; the frames stay byte-identical on any machine).
set_source_files_properties(sensor/ray_caster.cc sensor/sensor_model.cc
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

# Tests (one per source, beside it)
posebench_add_test(sim/ray_caster_test SOURCES sensor/ray_caster_test.cc LIBS posebench::sim)
posebench_add_test(sim/sensor_model_test SOURCES sensor/sensor_model_test.cc LIBS posebench::sim)
posebench_add_test(sim/render_benchmark_test SOURCES sensor/render_benchmark_test.cc
  LIBS posebench::sim)
posebench_add_test(sim/procedural_objects_test SOURCES objects/procedural_objects_test.cc
  LIBS posebench::sim opencv_features2d opencv_imgproc nlohmann_json::nlohmann_json)
posebench_add_test(sim/turntable_test SOURCES rigs/turntable_test.cc
  LIBS posebench::sim opencv_imgproc)

target_compile_definitions(posebench_sim PRIVATE POSEBENCH_DEFAULT_MESHES_DIR="${PROJECT_SOURCE_DIR}/meshes")
# PCL reads the clouds --write-clouds writes (only this test links pcl_io; see the note in
# recognizer/features/CMakeLists.txt on why PCL libraries are found with find_library).
find_library(POSEBENCH_PCL_IO_LIBRARY pcl_io REQUIRED)
posebench_add_test(sim/pcd_pcl_test SOURCES rigs/pcd_pcl_test.cc
  LIBS posebench::sim pcl_common ${POSEBENCH_PCL_IO_LIBRARY})
posebench_add_test(sim/camera_rig_test SOURCES rigs/camera_rig_test.cc LIBS posebench::sim)
posebench_add_test(sim/scene_file_test SOURCES scene_file_test.cc LIBS posebench::sim)
posebench_add_test(sim/bullet_world_test SOURCES physics/bullet_world_test.cc LIBS posebench::sim)
posebench_add_test(sim/scene_generator_test SOURCES rigs/scene_generator_test.cc LIBS posebench::sim)
posebench_add_test(sim/scene_benchmark_test SOURCES rigs/scene_benchmark_test.cc LIBS posebench::sim)
posebench_add_test(sim/make_scene_test SOURCES make_scene_test.cc LIBS posebench::sim)
posebench_add_test(sim/occlusion_sweep_test SOURCES rigs/occlusion_sweep_test.cc LIBS posebench::sim)
