tumblegrasp_add_benchmark(bench_database SOURCES bench_database.cpp LIBS tumblegrasp::database)
