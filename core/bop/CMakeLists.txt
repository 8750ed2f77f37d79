# core/bop/: the data contract, BOP datasets (writer, reader, gt_info) and BOP results files
# (results CSV and the per-stage timing beside it). Uses core/ and core/io/.
posebench_add_library(core_bop
  SOURCES
    bop_json.cc
    bop_images.cc
    gt_info.cc
    bop_writer.cc
    bop_reader.cc
    results_csv.cc
    stage_timing.cc
  PUBLIC_LIBS
    posebench::core_io
  PRIVATE_LIBS
    opencv_imgcodecs
    nlohmann_json::nlohmann_json
)

posebench_add_test(core/bop_dataset_test SOURCES bop_dataset_test.cc
  LIBS posebench::core_bop posebench::core_io)
posebench_add_test(core/gt_info_test SOURCES gt_info_test.cc LIBS posebench::core_bop)
posebench_add_test(core/results_csv_test SOURCES results_csv_test.cc LIBS posebench::core_bop)
posebench_add_test(core/stage_timing_test SOURCES stage_timing_test.cc LIBS posebench::core_bop)
