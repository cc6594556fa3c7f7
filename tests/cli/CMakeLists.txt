find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

tumblegrasp_add_test(test_cli_db SOURCES test_cli_db.cpp
  LIBS tumblegrasp::database tumblegrasp::planner tumblegrasp::dynamics SQLite::SQLite3 nlohmann_json::nlohmann_json
  LABELS "cli;database")
add_dependencies(test_cli_db tumblegrasp)

tumblegrasp_add_test(test_cli_model SOURCES test_cli_model.cpp
  LIBS tumblegrasp::planner tumblegrasp::dynamics nlohmann_json::nlohmann_json LABELS cli)
add_dependencies(test_cli_model tumblegrasp)

# plan-one twice in two processes, db diff, the outside re-check and lookup on its output (slow: two
# plans at rest run at once); on the tiny grid's rest entry plan-one --warm-start, simulate
# --outliers and --allow-outside (seconds each).
tumblegrasp_add_test(test_cli_plan SOURCES test_cli_plan.cpp
  LIBS tumblegrasp_test_recheck nlohmann_json::nlohmann_json LABELS "cli;slow" TIMEOUT 1200)
add_dependencies(test_cli_plan tumblegrasp)

# scripts/plot_entry.py through the binary (Debian's python3-matplotlib, scripts/install-deps.sh).
tumblegrasp_add_test(test_cli_plot SOURCES test_cli_plot.cpp
  LIBS tumblegrasp::database tumblegrasp::planner LABELS cli)
add_dependencies(test_cli_plot tumblegrasp)

# tumblegrasp generate through the binary on the tiny test grid (tests/cli/data/tiny_grid.yaml):
# fill, resume, determinism across job counts and shards, SIGKILL/SIGTERM, worker crashes, time
# limits, the neighbour sweep, bad input (slow: each case plans the grid at least once).
tumblegrasp_add_test(test_cli_generate SOURCES test_cli_generate.cpp
  LIBS tumblegrasp::database nlohmann_json::nlohmann_json LABELS "cli;slow" TIMEOUT 1200)
add_dependencies(test_cli_generate tumblegrasp)

# scripts/plot_grid.py on synthetic grid databases (statuses, kinds, out-of-range nodes, errors).
add_test(NAME plot_grid_script COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/../scripts/test_plot_grid.sh
                                        ${PROJECT_SOURCE_DIR}/scripts/plot_grid.py)
set_tests_properties(plot_grid_script PROPERTIES LABELS "cli;scripts" TIMEOUT 120)

# db export's collision distances and plot_entry.py's distance panel on a key planned by plan-one
# with a collision section (tests/cli/data/tiny_grid.yaml plus the section; about 5 s per plan).
tumblegrasp_add_test(test_cli_distances SOURCES test_cli_distances.cpp
  LIBS tumblegrasp::database tumblegrasp::planner tumblegrasp::dynamics nlohmann_json::nlohmann_json LABELS cli
  TIMEOUT 300)
add_dependencies(test_cli_distances tumblegrasp)

# tumblegrasp --version: version, git revision, database schema.
tumblegrasp_add_test(test_cli_version SOURCES test_cli_version.cpp LIBS tumblegrasp::database LABELS cli)
target_compile_definitions(test_cli_version PRIVATE TUMBLEGRASP_PROJECT_VERSION="${PROJECT_VERSION}")
add_dependencies(test_cli_version tumblegrasp)

# README.md's C++ example is a part of examples/01_lookup.cpp (which example_01_lookup builds and runs).
tumblegrasp_add_test(test_readme_example SOURCES test_readme_example.cpp LABELS "cli;examples")

# Faults around generate, db merge and db export (issue 27): the writer lock, a full disk (a tmpfs
# in the test's own mount namespace when root, else a file-size limit), read-only targets (slow:
# the disk-full case plans the 3-node row of the tiny grid).
tumblegrasp_add_test(test_cli_generate_faults SOURCES test_cli_generate_faults.cpp
  LIBS tumblegrasp::database nlohmann_json::nlohmann_json LABELS "cli;slow" TIMEOUT 600)
add_dependencies(test_cli_generate_faults tumblegrasp)
