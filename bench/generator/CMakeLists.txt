tumblegrasp_add_benchmark(bench_generate SOURCES bench_generate.cpp LIBS tumblegrasp::generator)
