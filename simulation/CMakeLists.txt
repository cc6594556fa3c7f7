# Closed-loop simulation (offline): the plant, and later the camera model and the runner.
# Depends on control, dynamics, synthesizer and database (DESIGN.md layout); the plant integrates
# with its own fixed-step RK4 (tests/simulation shows its order), so SUNDIALS is not needed.
tumblegrasp_add_component(simulation
  SOURCES src/plant.cpp src/closed_loop.cpp src/monte_carlo.cpp
  PUBLIC_DEPS tumblegrasp::control tumblegrasp::dynamics tumblegrasp::synthesizer tumblegrasp::core)
