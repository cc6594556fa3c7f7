tumblegrasp_add_test(test_models SOURCES default_models_test.cpp LIBS tumblegrasp::planner tumblegrasp::dynamics
  LABELS models)
