tumblegrasp_add_test(test_models SOURCES test_default_models.cpp LIBS tumblegrasp::planner tumblegrasp::dynamics
  LABELS models)
