# posebench::recognizer: the MoG cross-correlation recognizer of seeds 000/001, with its SIFT
# keypoints (features/), visual vocabulary (vocabulary/) and pose mixtures (mog/); model_files/ is
# the binary container of the recognizer's files. Uses core/ only: never links or includes sim/,
# it takes RgbdFrame + CameraIntrinsics + camera poses.
add_subdirectory(model_files)
add_subdirectory(features)
add_subdirectory(vocabulary)
add_subdirectory(mog)
add_subdirectory(verify)

posebench_add_library(recognizer
  SOURCES
    recognizer.cc
    mog_method.cc
  PUBLIC_LIBS
    posebench_recognizer_features
    posebench_recognizer_global
    posebench_recognizer_shape
    posebench_recognizer_vocabulary
    posebench_recognizer_mog
    posebench_recognizer_model_files
    posebench_recognizer_verify
)

# Point pair features: a second method behind recognizer/method.h (uses this library).
add_subdirectory(ppf)
# Seed 002 (Tang et al.): a third method behind recognizer/method.h.
add_subdirectory(tang)
# Seed 003 (Liu et al.): a fourth method behind recognizer/method.h.
add_subdirectory(liu)

posebench_add_test(recognizer/recognizer_test SOURCES recognizer_test.cc LIBS posebench::recognizer)
