# core/io/: mesh files in and out (glTF via tinygltf, the rest via assimp; the GLB writer). Uses
# core/ only.
posebench_add_library(core_io
  SOURCES
    mesh_io.cc
    pcd.cc
    gltf_loader.cc
    assimp_loader.cc
    glb_writer.cc
    image_file.cc
    ply_reader.cc
    ply_writer.cc
  PUBLIC_LIBS
    posebench::core
  PRIVATE_LIBS
    opencv_imgcodecs
    opencv_imgproc
    nlohmann_json::nlohmann_json
    TinyGLTF::TinyGLTF
    posebench_assimp
    ZLIB::ZLIB
    PNG::PNG
)

# assimp is linked ahead of core_io on purpose: it guards against glTF loads binding to libdraco's
# copy of tinygltf (see posebench_assimp in the top-level CMakeLists.txt).
posebench_add_test(core/mesh_io_test SOURCES mesh_io_test.cc LIBS posebench_assimp posebench::core_io ZLIB::ZLIB)
posebench_add_test(core/glb_writer_test SOURCES glb_writer_test.cc
  LIBS posebench::core_io nlohmann_json::nlohmann_json)
posebench_add_test(core/ply_test SOURCES ply_test.cc LIBS posebench::core_io opencv_imgcodecs)
