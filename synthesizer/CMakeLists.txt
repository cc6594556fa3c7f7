# Real-time synthesizer: trajectory representation, entries and table lookup, Eq. 16, C ABI.
# Eigen (and the header-only core) only: a controller links this and nothing else.
set(TUMBLEGRASP_SYNTHESIZER_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/bspline.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/sampled_reference.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/entry.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/kd_tree.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/table.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rigidization.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/c_api.cpp)
# Exposed so the real-time proof test can compile the same sources with its own definitions
# (EIGEN_RUNTIME_NO_MALLOC, assertions on) instead of trusting a library built with other flags.
set_property(GLOBAL PROPERTY TUMBLEGRASP_SYNTHESIZER_SOURCES ${TUMBLEGRASP_SYNTHESIZER_SOURCES})
set_property(GLOBAL PROPERTY TUMBLEGRASP_SYNTHESIZER_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

tumblegrasp_add_component(synthesizer
  SOURCES ${TUMBLEGRASP_SYNTHESIZER_SOURCES}
  PUBLIC_DEPS Eigen3::Eigen tumblegrasp::core)
