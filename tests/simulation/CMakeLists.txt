tumblegrasp_add_test(test_simulation
  SOURCES test_plant.cpp
  LIBS tumblegrasp::simulation
  LABELS simulation)

tumblegrasp_add_test(test_closed_loop
  SOURCES test_closed_loop.cpp
  LIBS tumblegrasp::simulation
  LABELS simulation)

# End to end through the CLI on a freshly planned database (minutes: label slow).
add_test(NAME simulate_cli_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_simulate_cli.sh $<TARGET_FILE:tumblegrasp>
                 ${CMAKE_CURRENT_BINARY_DIR}/simulate_cli_work)
set_tests_properties(simulate_cli_end_to_end PROPERTIES LABELS "simulation;cli;slow" TIMEOUT 1800)
