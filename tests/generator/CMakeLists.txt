# The generator's sweep state and frontier rule, without planning.
tumblegrasp_add_test(test_generator_sweep_state SOURCES test_sweep_state.cpp LIBS tumblegrasp::generator LABELS generator)
