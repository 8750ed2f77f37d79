# posebench::recognizer_vocabulary: the k-means visual vocabulary and the binary container
# (binary_io) the recognizer's files use.
posebench_add_library(recognizer_vocabulary
  SOURCES
    vocabulary.cc
    binary_io.cc
  PUBLIC_LIBS
    posebench::core
    opencv_core
)

posebench_add_test(recognizer/vocabulary_test SOURCES vocabulary_test.cc
  LIBS posebench::recognizer_vocabulary posebench::recognizer_features opencv_imgcodecs)
