# The posebench executable: main.cc and the flag files (one per command family) only parse
# flags; every job is a typed function in pipelines/, so tests call those functions directly.
add_executable(posebench
  main.cc
  datagen_flags.cc
  recognize_flags.cc
  evaluate_flags.cc
  bench_flags.cc
  inspect_flags.cc)
target_link_libraries(posebench PRIVATE posebench::pipelines CLI11::CLI11)
target_compile_options(posebench PRIVATE ${POSEBENCH_WARNINGS})
