# posebench::sim: the simulator. Embree and Bullet are linked PRIVATE and their headers are
# included in one .cc each (sensor/ray_caster.cc, physics/bullet_world.cc).
posebench_add_library(sim
  SOURCES
    # objects/: the procedural household object set (make-objects)
    objects/procedural_objects.cc
    # sensor/: the Embree ray caster, shading and noise models
    # physics/: Bullet settling
    physics/bullet_world.cc
    # rigs/: turntable, orbits, trajectories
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

# Tests (one per source, beside it)
posebench_add_test(sim/procedural_objects_test SOURCES objects/procedural_objects_test.cc
  LIBS posebench::sim opencv_features2d opencv_imgproc nlohmann_json::nlohmann_json)
