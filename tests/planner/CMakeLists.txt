tumblegrasp_add_test(test_planner SOURCES scenario_test.cpp approach_test.cpp LIBS tumblegrasp::planner)
