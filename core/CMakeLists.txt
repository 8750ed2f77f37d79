# posebench::core: poses, cameras, frames, meshes and their I/O, errors. No simulator code here.
posebench_add_library(core
  SOURCES
    error.cc
    json_field.cc
    pose.cc
    camera.cc
    mesh.cc
    mesh_io.cc
    gltf_loader.cc
    assimp_loader.cc
    glb_writer.cc
    atomic_file.cc
    bop_dataset.cc
    progress.cc
    parallel.cc
  PUBLIC_LIBS
    Eigen3::Eigen
    opencv_core
    spdlog::spdlog
    Threads::Threads
    nlohmann_json::nlohmann_json
  PRIVATE_LIBS
    opencv_imgcodecs
    opencv_imgproc
    nlohmann_json::nlohmann_json
    TinyGLTF::TinyGLTF
    posebench_assimp
)

posebench_add_test(core/pose_test SOURCES pose_test.cc LIBS posebench::core)
posebench_add_test(core/mesh_test SOURCES mesh_test.cc LIBS posebench::core)
# assimp is linked ahead of core on purpose: it guards against glTF loads binding to libdraco's
# copy of tinygltf (see posebench_assimp in the top-level CMakeLists.txt).
posebench_add_test(core/mesh_io_test SOURCES mesh_io_test.cc LIBS posebench_assimp posebench::core)
posebench_add_test(core/glb_writer_test SOURCES glb_writer_test.cc
  LIBS posebench::core nlohmann_json::nlohmann_json)
posebench_add_test(core/bop_dataset_test SOURCES bop_dataset_test.cc LIBS posebench::core)
posebench_add_test(core/json_field_test SOURCES json_field_test.cc LIBS posebench::core)
