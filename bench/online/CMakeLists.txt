tumblegrasp_add_benchmark(bench_refine SOURCES bench_refine.cpp LIBS tumblegrasp::online)
