tumblegrasp_add_benchmark(bench_approach SOURCES bench_approach.cpp LIBS tumblegrasp::planner)
tumblegrasp_add_benchmark(bench_plan SOURCES bench_plan.cpp LIBS tumblegrasp::planner)
tumblegrasp_add_benchmark(bench_keys SOURCES bench_keys.cpp LIBS tumblegrasp::planner)
