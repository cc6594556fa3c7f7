# Closed-loop simulation (offline): the plant, and later the camera model and the runner.
# Depends on control, dynamics, synthesizer and database (DESIGN.md layout); the plant integrates
# with its own fixed-step RK4 (tests/simulation shows its order), so SUNDIALS is not needed.
# nlohmann_json (header-only) writes summary.json and monte_carlo.json; no public header includes
# it, so the installed component does not depend on it (BUILD_INTERFACE).
find_package(nlohmann_json 3.10 REQUIRED)
tumblegrasp_add_component(simulation
  SOURCES src/plant.cpp src/closed_loop.cpp src/camera.cpp src/phases.cpp src/limit_monitor.cpp src/recorder.cpp
          src/run_log.cpp src/json_text.cpp src/record_files.cpp src/monte_carlo.cpp
  PUBLIC_DEPS tumblegrasp::control tumblegrasp::dynamics tumblegrasp::synthesizer tumblegrasp::core
  PRIVATE_DEPS $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
