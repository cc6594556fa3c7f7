# The generator's sweep state and frontier rule, without planning.
tumblegrasp_add_test(generator_sweep_state_test SOURCES sweep_state_test.cpp LIBS tumblegrasp::generator LABELS generator)
