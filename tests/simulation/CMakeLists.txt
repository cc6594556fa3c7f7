tumblegrasp_add_test(test_simulation
  SOURCES test_plant.cpp
  LIBS tumblegrasp::simulation
  LABELS simulation)

tumblegrasp_add_test(test_closed_loop
  SOURCES test_closed_loop.cpp
  LIBS tumblegrasp::simulation
  LABELS simulation)
