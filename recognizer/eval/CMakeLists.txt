# posebench::recognizer_eval: BOP results files, pose errors (bop_toolkit definitions), matching
# and BOP 2019 scores. Depth renders for VSD are inputs (made by tools/), so no sim/ here.
posebench_add_library(recognizer_eval
  SOURCES
    results_csv.cc
    pose_error.cc
    matching.cc
    stage_timing.cc
  PUBLIC_LIBS
    posebench::core
)

posebench_add_test(recognizer/results_csv_test SOURCES results_csv_test.cc
  LIBS posebench::recognizer_eval)
posebench_add_test(recognizer/pose_error_test SOURCES pose_error_test.cc
  LIBS posebench::recognizer_eval)
posebench_add_test(recognizer/matching_test SOURCES matching_test.cc
  LIBS posebench::recognizer_eval)
posebench_add_test(recognizer/stage_timing_test SOURCES stage_timing_test.cc
  LIBS posebench::recognizer_eval)
