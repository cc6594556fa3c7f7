# The grid generator: node order, global search per node in a crash-isolated process pool (one
# Ipopt per process), resume, shards, the neighbour-consistency sweep. POSIX (fork, waitpid).
tumblegrasp_add_component(generator
  SOURCES src/grid.cpp src/process_pool.cpp src/generate.cpp src/sweep.cpp src/sweep_state.cpp src/write_failure.cpp src/test_hooks.cpp src/check_neighbours.cpp
  PUBLIC_DEPS tumblegrasp::planner tumblegrasp::database)
