# posebench::recognizer_verify: hypothesis verification against measured depth and point-to-plane
# ICP refinement, on the model's surface sample; the selection of verified detections. Uses core/
# and the model-file container only.
posebench_add_library(recognizer_verify
  SOURCES
    surface.cc
    verification.cc
    selection.cc
  PUBLIC_LIBS
    posebench::core
    posebench::recognizer_model_files
)

posebench_add_test(recognizer/verification_test SOURCES verification_test.cc
  LIBS posebench::recognizer_verify)
