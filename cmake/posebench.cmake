# Helpers so that every library and test is declared the same way.

set(POSEBENCH_WARNINGS -Wall -Wextra)

# posebench_add_library(NAME SOURCES ... [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# Defines target posebench_NAME with alias posebench::NAME; includes are rooted at the project.
function(posebench_add_library NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(posebench_${NAME} STATIC ${ARG_SOURCES})
  add_library(posebench::${NAME} ALIAS posebench_${NAME})
  target_include_directories(posebench_${NAME} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(posebench_${NAME} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  target_compile_options(posebench_${NAME} PRIVATE ${POSEBENCH_WARNINGS})
endfunction()

# posebench_add_test(FOLDER/NAME SOURCES ... [LIBS ...] [LABELS ...])
# The CTest name is FOLDER/NAME (e.g. core/pose_test); the executable FOLDER_NAME.
function(posebench_add_test NAME)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  string(REPLACE "/" "_" target ${NAME})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} posebench::test_support)
  target_compile_options(${target} PRIVATE ${POSEBENCH_WARNINGS})
  add_test(NAME ${NAME} COMMAND ${target})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * ${POSEBENCH_TIMEOUT_SCALE}")
  set_tests_properties(${NAME} PROPERTIES TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "POSEBENCH_SOURCE_DIR=${PROJECT_SOURCE_DIR};POSEBENCH_BINARY_DIR=${PROJECT_BINARY_DIR}")
  if(ARG_LABELS)
    set_tests_properties(${NAME} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()

# posebench_add_benchmark(NAME SOURCES ... [LIBS ...]): a Google Benchmark binary, not a test.
function(posebench_add_benchmark NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${NAME} ${ARG_SOURCES})
  target_link_libraries(${NAME} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  target_compile_options(${NAME} PRIVATE ${POSEBENCH_WARNINGS})
endfunction()
