tumblegrasp_add_benchmark(bench_synthesizer
  SOURCES bench_synthesizer.cpp
  LIBS tumblegrasp::synthesizer)
# Shares the entry builders of the tests (one definition of a consistent synthetic entry).
target_include_directories(bench_synthesizer PRIVATE ${PROJECT_SOURCE_DIR}/tests/synthesizer)
