# core/: the types and utilities every layer uses (poses, cameras, frames, meshes, errors,
# parallel loops, progress, atomic files, JSON fields). It includes nothing above it.
posebench_add_library(core
  SOURCES
    error.cc
    json_field.cc
    pose.cc
    camera.cc
    mesh.cc
    atomic_file.cc
    progress.cc
    parallel.cc
    util.cc
    output_folder.cc
    texture.cc
  PUBLIC_LIBS
    Eigen3::Eigen
    opencv_core
    spdlog::spdlog
    Threads::Threads
    nlohmann_json::nlohmann_json
  PRIVATE_LIBS
    nlohmann_json::nlohmann_json
    opencv_imgproc
)

posebench_add_test(core/pose_test SOURCES pose_test.cc LIBS posebench::core)
posebench_add_test(core/mesh_test SOURCES mesh_test.cc LIBS posebench::core)
posebench_add_test(core/util_test SOURCES util_test.cc LIBS posebench::core)
posebench_add_test(core/json_field_test SOURCES json_field_test.cc LIBS posebench::core)

add_subdirectory(io)
add_subdirectory(bop)
