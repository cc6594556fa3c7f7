# Online refinement of a looked-up entry (beyond the paper): re-plans the approach and the
# rigidization for the estimated tumble state on a worker thread, warm-started from the entry.
# Links the planner (Ipopt), so it sits above it; the synthesizer stays solver-free.
find_package(Threads REQUIRED)
tumblegrasp_add_component(online
  SOURCES src/refiner.cpp
  PUBLIC_DEPS tumblegrasp::planner tumblegrasp::synthesizer tumblegrasp::core Threads::Threads)
