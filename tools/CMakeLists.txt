# The posebench executable: main.cc only parses flags; every job is a typed function in
# pipelines/, so tests call those functions directly.
add_executable(posebench main.cc)
target_link_libraries(posebench PRIVATE posebench::pipelines CLI11::CLI11)
target_compile_options(posebench PRIVATE ${POSEBENCH_WARNINGS})
