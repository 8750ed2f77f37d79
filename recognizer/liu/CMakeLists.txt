# posebench::recognizer_liu: seed 003 (Liu et al.), farthest-point spheres, the stacked point
# feature encoder, 6-D voting and ICP behind recognizer/method.h (issue 23).
#
# LibTorch (Debian's libtorch-dev 1.13) trains the encoder. It is built into a module of its own,
# loaded with dlopen when training runs: a process that links libtorch pays 0.52 s of start-up
# (measured), and posebench starts hundreds of times in the tests. Recognition uses the Eigen
# forward pass of encoder.cc and never loads torch.
find_package(Torch 1.13 CONFIG REQUIRED)
add_library(posebench_liu_torch MODULE encoder_train_torch.cc)
target_include_directories(posebench_liu_torch PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(posebench_liu_torch PRIVATE torch)
target_compile_options(posebench_liu_torch PRIVATE ${POSEBENCH_WARNINGS})
set_target_properties(posebench_liu_torch PROPERTIES CXX_VISIBILITY_PRESET hidden)

posebench_add_library(recognizer_liu
  SOURCES
    encoder.cc
    encoder_train.cc
    liu.cc
    liu_sampling.cc
    liu_train.cc
  PUBLIC_LIBS
    posebench::recognizer
  PRIVATE_LIBS
    opencv_flann
    ${CMAKE_DL_LIBS}
)
target_compile_definitions(posebench_recognizer_liu
  PRIVATE POSEBENCH_LIU_TORCH_MODULE="$<TARGET_FILE:posebench_liu_torch>")
# Whatever links the trainer gets the module built with it.
add_dependencies(posebench_recognizer_liu posebench_liu_torch)

posebench_add_test(recognizer/liu_encoder_test SOURCES encoder_test.cc
  LIBS posebench::recognizer_liu)
posebench_add_test(recognizer/liu_sampling_test SOURCES liu_sampling_test.cc
  LIBS posebench::recognizer_liu)
