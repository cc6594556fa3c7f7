tumblegrasp_add_benchmark(bench_control
  SOURCES bench_control.cpp
  LIBS tumblegrasp::control tumblegrasp::simulation)
# The closed-loop benchmark uses the tests' synthetic entry (one definition of a consistent entry).
target_include_directories(bench_control PRIVATE ${PROJECT_SOURCE_DIR}/tests/simulation)
