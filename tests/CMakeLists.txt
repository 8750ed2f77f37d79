# Shared test support and the end-to-end / CLI tests.
add_library(posebench_test_support STATIC support/test_support.cc support/test_data.cc
  support/test_main.cc)
add_library(posebench::test_support ALIAS posebench_test_support)
target_include_directories(posebench_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posebench_test_support PUBLIC posebench::core GTest::gtest GTest::gmock)
target_compile_definitions(posebench_test_support PRIVATE
  POSEBENCH_DEFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  POSEBENCH_DEFAULT_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_compile_options(posebench_test_support PRIVATE ${POSEBENCH_WARNINGS})

posebench_add_test(tests/cli_test SOURCES cli_test.cc LIBS posebench::core_bop)
add_dependencies(tests_cli_test posebench)
posebench_add_test(tests/turntable_cli_test SOURCES turntable_cli_test.cc LIBS posebench::core_bop)
add_dependencies(tests_turntable_cli_test posebench)
posebench_add_test(tests/vocab_test SOURCES vocab_test.cc LIBS posebench::pipelines opencv_imgcodecs opencv_imgproc)
posebench_add_test(tests/evaluate_test SOURCES evaluate_test.cc
  LIBS posebench::pipelines nlohmann_json::nlohmann_json)
posebench_add_test(tests/recognizer_cli_test SOURCES recognizer_cli_test.cc
  LIBS posebench::recognizer posebench::core_bop nlohmann_json::nlohmann_json TIMEOUT 600)
add_dependencies(tests_recognizer_cli_test posebench)
# Kill and resume (issue 25): three jobs, each its own CTest test so that they run in parallel.
add_executable(tests_kill_resume_test kill_resume_test.cc)
target_link_libraries(tests_kill_resume_test PRIVATE posebench::test_support nlohmann_json::nlohmann_json)
target_compile_options(tests_kill_resume_test PRIVATE ${POSEBENCH_WARNINGS})
add_dependencies(tests_kill_resume_test posebench)
foreach(job Turntable SceneGeneration SuiteRunner)
  add_test(NAME tests/kill_resume_${job} COMMAND tests_kill_resume_test --gtest_filter=*.${job}*)
  math(EXPR timeout "300 * ${POSEBENCH_TIMEOUT_SCALE}")
  set_tests_properties(tests/kill_resume_${job} PROPERTIES TIMEOUT ${timeout}
    ENVIRONMENT "POSEBENCH_SOURCE_DIR=${PROJECT_SOURCE_DIR};POSEBENCH_BINARY_DIR=${PROJECT_BINARY_DIR}")
endforeach()
posebench_add_test(tests/run_suite_test SOURCES run_suite_test.cc
  LIBS posebench::pipelines nlohmann_json::nlohmann_json)
add_dependencies(tests_run_suite_test posebench)  # the gate's exit code and line, through the CLI
# The regression gate (issue 6): the fixed-seed suite must pass its thresholds, so CI fails when
# accuracy drops. --force: never reuse stages of an earlier build.
add_test(NAME tests/regression_suite
  COMMAND $<TARGET_FILE:posebench> run ${PROJECT_SOURCE_DIR}/scenes/regression_suite.json
          --work ${PROJECT_BINARY_DIR}/regression_work --quiet --force)
math(EXPR timeout "600 * ${POSEBENCH_TIMEOUT_SCALE}")
set_tests_properties(tests/regression_suite PROPERTIES TIMEOUT ${timeout}
  FIXTURES_SETUP regression_pages)
# Its pages in a real browser (issue 17): headless Chromium (installed by tools/dev.sh) loads the
# verdict and the report as a user opens them: no console message, the page rendered, the
# screenshot not blank. Skipped (exit 77) without Chromium.
add_test(NAME tests/report_in_browser
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.sh
          ${PROJECT_BINARY_DIR}/regression_work/verdict.html
          ${PROJECT_BINARY_DIR}/regression_work/report/report.html)
set_tests_properties(tests/report_in_browser PROPERTIES FIXTURES_REQUIRED regression_pages
  SKIP_RETURN_CODE 77 TIMEOUT 300)
# The user's path as a gate (issues 20, 21): scans the project did not make, in random resting
# poses, found by mopg, ppf, tang and liu side by side (fused and single frame), each against its
# thresholds.
# Skipped (exit 77) when ../shared/meshes is not beside the project root.
add_test(NAME tests/peers_suite
  COMMAND bash -c "if [ -d \"$1/../shared/meshes\" ]; then exec \"$2\" run \"$1/scenes/peers_suite.json\" --work \"$3/peers_work\" --quiet --force; else echo 'skipped: ../shared/meshes not found beside the project root'; exit 77; fi"
          bash ${PROJECT_SOURCE_DIR} $<TARGET_FILE:posebench> ${PROJECT_BINARY_DIR})
# With tang and liu it takes 464 s alone on 2 cores and over 600 s beside the other tests (liu's
# training 170 s of it; measured 2026-12-22), hence its own limit.
math(EXPR peers_timeout "1200 * ${POSEBENCH_TIMEOUT_SCALE}")
set_tests_properties(tests/peers_suite PROPERTIES TIMEOUT ${peers_timeout} SKIP_RETURN_CODE 77)

# The layout's include edges (README.md, "Layout"): the check on the tree, and the check's own test.
add_test(NAME tools/check_layers COMMAND bash ${PROJECT_SOURCE_DIR}/tools/check_layers.sh ${PROJECT_SOURCE_DIR})
add_test(NAME tools/check_layers_test COMMAND bash ${PROJECT_SOURCE_DIR}/tools/check_layers_test.sh)
# Every C++ source follows .clang-format (clang-format is installed by tools/dev.sh).
add_test(NAME tools/check_format COMMAND bash ${PROJECT_SOURCE_DIR}/tools/check_format.sh ${PROJECT_SOURCE_DIR})

# The fuzz test of every parser the CLI exposes (tests/fuzz/README.md): seeded mutations of seed
# inputs, each run through the posebench binary and judged by the CLI's contract. Here a fixed
# seed and 120 cases (about 30 s on 2 cores, plus 8 s per hang); `bash tools/dev.sh fuzz` runs
# thousands. It fails when any case fails. Not posebench_add_test: it is a plain program (it
# forks, has no gtest main); its mutator has a unit test of its own.
add_executable(tests_fuzz fuzz/fuzz_main.cc fuzz/mutator.cc fuzz/runner.cc fuzz/seeds.cc)
target_include_directories(tests_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(tests_fuzz PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(tests_fuzz PRIVATE ${POSEBENCH_WARNINGS})
target_compile_definitions(tests_fuzz PRIVATE POSEBENCH_DEFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(tests_fuzz posebench)
math(EXPR case_timeout "8 * ${POSEBENCH_TIMEOUT_SCALE}")
math(EXPR timeout "600 * ${POSEBENCH_TIMEOUT_SCALE}")
add_test(NAME tests/fuzz COMMAND tests_fuzz --seed 1 --cases 120 --timeout ${case_timeout} --jobs 2)
set_tests_properties(tests/fuzz PROPERTIES TIMEOUT ${timeout}
  ENVIRONMENT "POSEBENCH_SOURCE_DIR=${PROJECT_SOURCE_DIR};POSEBENCH_BINARY_DIR=${PROJECT_BINARY_DIR}")
posebench_add_test(tests/fuzz_mutator_test SOURCES fuzz/mutator_test.cc fuzz/mutator.cc
  LIBS nlohmann_json::nlohmann_json)
posebench_add_test(tests/pose_training_test SOURCES pose_training_test.cc
  LIBS posebench::core_bop TIMEOUT 600)
add_dependencies(tests_pose_training_test posebench)
# Texture filtering as a SIFT recognizer sees it (issue 18 item 1).
posebench_add_test(tests/texture_filter_test SOURCES texture_filter_test.cc
  LIBS posebench::sim opencv_features2d opencv_imgproc)
