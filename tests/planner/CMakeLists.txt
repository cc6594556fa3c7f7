tumblegrasp_add_test(test_planner SOURCES test_scenario.cpp test_approach.cpp test_tracking.cpp test_rigidization.cpp test_hessian.cpp test_workspace.cpp test_utf8.cpp test_stall_rule.cpp LIBS tumblegrasp::planner
  LABELS planner)
# test_utf8.cpp, test_stall_rule.cpp: private headers of the planner (planner/src/utf8.hpp, stall_rule.hpp).
target_include_directories(test_planner PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
tumblegrasp_add_test(test_planner_solve SOURCES test_approach_solve.cpp test_rigidization_solve.cpp LIBS tumblegrasp::planner
  LABELS planner slow)
tumblegrasp_add_test(test_failure_record SOURCES test_failure_record.cpp LIBS tumblegrasp::planner LABELS planner)
tumblegrasp_add_test(test_entry_recheck SOURCES test_entry_recheck.cpp LIBS tumblegrasp_test_recheck
  LABELS planner)
tumblegrasp_add_test(test_plan SOURCES test_plan.cpp LIBS tumblegrasp::planner tumblegrasp_test_recheck
  LABELS planner slow)
tumblegrasp_add_test(test_plan_acceptance SOURCES test_acceptance.cpp LIBS tumblegrasp::planner tumblegrasp_test_recheck
  LABELS planner slow)
tumblegrasp_add_test(test_global_search SOURCES test_global_search.cpp LIBS tumblegrasp::planner LABELS planner slow)
# OMPL seeds: a private header of the planner (planner/src/ompl_seed.hpp).
tumblegrasp_add_test(test_ompl_seed SOURCES test_ompl_seed.cpp LIBS tumblegrasp::planner LABELS planner)
target_include_directories(test_ompl_seed PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
tumblegrasp_add_test(test_plan_obstacle SOURCES test_plan_obstacle.cpp LIBS tumblegrasp::planner LABELS planner slow)
