tumblegrasp_add_benchmark(bench_approach SOURCES bench_approach.cpp LIBS tumblegrasp::planner)
