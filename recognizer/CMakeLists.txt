# posebench::recognizer: the MoG cross-correlation recognizer of seeds 000/001 and eval/.
# Never links or includes sim/: it takes RgbdFrame + CameraIntrinsics + camera poses only.
add_subdirectory(features)
add_subdirectory(vocabulary)
add_subdirectory(mog)
add_subdirectory(eval)

posebench_add_library(recognizer
  SOURCES
    recognizer.cc
  PUBLIC_LIBS
    posebench_recognizer_features
    posebench_recognizer_vocabulary
    posebench_recognizer_mog
    posebench_recognizer_eval
)

posebench_add_test(recognizer/recognizer_test SOURCES recognizer_test.cc LIBS posebench::recognizer)
