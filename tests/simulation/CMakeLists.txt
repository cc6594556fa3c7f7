tumblegrasp_add_test(test_simulation
  SOURCES test_plant.cpp
  LIBS tumblegrasp::simulation
  LABELS simulation)
