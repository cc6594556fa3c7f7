find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)

set(TUMBLEGRASP_DYNAMICS_SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/model.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/urdf.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/payload.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/target.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/free_floating.cpp
    CACHE INTERNAL "dynamics sources (also compiled into the no-allocation test)")

tumblegrasp_add_component(dynamics
  SOURCES ${TUMBLEGRASP_DYNAMICS_SOURCES}
  PUBLIC_DEPS Eigen3::Eigen tumblegrasp::core
  PRIVATE_DEPS urdfdom::urdfdom_model console_bridge::console_bridge)
