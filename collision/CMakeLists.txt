find_package(fcl 0.7 REQUIRED)

tumblegrasp_add_component(collision
  SOURCES src/collision.cpp src/soft_minimum.cpp
  PUBLIC_DEPS tumblegrasp::dynamics
  PRIVATE_DEPS fcl)
