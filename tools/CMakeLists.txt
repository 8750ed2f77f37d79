# The posebench executable: main.cc only parses arguments; every job is a typed function in
# posebench::tools (or core/sim), so tests call those functions directly.
posebench_add_library(tools
  SOURCES
    mesh_info.cc
    bench_load.cc
    preview.cc
    version.cc
    vocab.cc
    recognize_commands.cc
    evaluate.cc
    report_plots.cc
    run_suite.cc
  PUBLIC_LIBS
    posebench::core
    posebench::sim
    posebench::recognizer
  PRIVATE_LIBS
    nlohmann_json::nlohmann_json
    posebench_assimp
    opencv_core
    opencv_imgproc
    opencv_imgcodecs
)


add_executable(posebench main.cc)
target_link_libraries(posebench PRIVATE posebench::tools CLI11::CLI11)
target_compile_options(posebench PRIVATE ${POSEBENCH_WARNINGS})
target_compile_definitions(posebench_tools PRIVATE
  POSEBENCH_VERSION="${PROJECT_VERSION}"
  POSEBENCH_EMBREE_VERSION="${embree_VERSION}"
  POSEBENCH_PCL_VERSION="${PCL_VERSION}"
  POSEBENCH_DEFAULT_VOCABULARY="${PROJECT_SOURCE_DIR}/recognizer/data/vocabulary_200.pbvocab")
