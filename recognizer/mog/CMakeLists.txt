# posebench::recognizer_mog: pose mixtures (online learning), their cross-correlation and modes.
posebench_add_library(recognizer_mog
  SOURCES
    mixture.cc
    correlation.cc
    modes.cc
  PUBLIC_LIBS
    posebench::core
)

posebench_add_test(recognizer/mixture_test SOURCES mixture_test.cc LIBS posebench::recognizer_mog)
posebench_add_test(recognizer/correlation_test SOURCES correlation_test.cc
  LIBS posebench::recognizer_mog)
posebench_add_test(recognizer/modes_test SOURCES modes_test.cc LIBS posebench::recognizer_mog)
