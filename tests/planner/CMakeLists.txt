tumblegrasp_add_test(test_planner SOURCES scenario_test.cpp approach_test.cpp tracking_test.cpp rigidization_test.cpp hessian_test.cpp workspace_test.cpp utf8_test.cpp LIBS tumblegrasp::planner
  LABELS planner)
# utf8_test.cpp: a private header of the scenario loader (planner/src/utf8.hpp).
target_include_directories(test_planner PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
tumblegrasp_add_test(test_planner_solve SOURCES approach_solve_test.cpp rigidization_solve_test.cpp LIBS tumblegrasp::planner
  LABELS planner slow)
tumblegrasp_add_test(test_failure_record SOURCES failure_record_test.cpp LIBS tumblegrasp::planner LABELS planner)
tumblegrasp_add_test(test_entry_recheck SOURCES entry_recheck_test.cpp LIBS tumblegrasp_test_recheck
  LABELS planner)
tumblegrasp_add_test(test_plan SOURCES plan_test.cpp LIBS tumblegrasp::planner tumblegrasp_test_recheck
  LABELS planner slow)
tumblegrasp_add_test(test_plan_collision SOURCES plan_collision_test.cpp LIBS tumblegrasp::planner LABELS planner slow)
tumblegrasp_add_test(test_plan_acceptance SOURCES acceptance_test.cpp LIBS tumblegrasp::planner tumblegrasp_test_recheck
  LABELS planner slow)
tumblegrasp_add_test(test_global_search SOURCES global_search_test.cpp LIBS tumblegrasp::planner LABELS planner slow)
# OMPL seeds: a private header of the planner (planner/src/ompl_seed.hpp).
tumblegrasp_add_test(test_ompl_seed SOURCES ompl_seed_test.cpp LIBS tumblegrasp::planner LABELS planner)
target_include_directories(test_ompl_seed PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
tumblegrasp_add_test(test_plan_obstacle SOURCES plan_obstacle_test.cpp LIBS tumblegrasp::planner LABELS planner slow)
