# posebench::recognizer_vocabulary: the k-means visual vocabulary, stored in the recognizer's
# binary container (model_files/).
posebench_add_library(recognizer_vocabulary
  SOURCES
    vocabulary.cc
  PUBLIC_LIBS
    posebench::core
    posebench::recognizer_model_files
    opencv_core
)

posebench_add_test(recognizer/vocabulary_test SOURCES vocabulary_test.cc
  LIBS posebench::recognizer_vocabulary posebench::recognizer_features opencv_imgcodecs)
