# posebench::recognizer_model_files: the versioned binary container (magic, kind, version, size,
# checksum) of the recognizer's files: vocabularies and object models.
posebench_add_library(recognizer_model_files
  SOURCES
    binary_io.cc
  PUBLIC_LIBS
    posebench::core
)
