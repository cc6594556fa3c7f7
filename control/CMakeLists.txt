# Real-time controllers (paper Sec. II-B, II-C, II-E): Target EKF, visual servo + Cartesian
# impedance on J_g, joint-space PD+ for rigidization. dynamics + synthesizer only: no solver, no
# SQLite (DESIGN.md layout). Every update call is noexcept and allocation-free after construction.
set(TUMBLEGRASP_CONTROL_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/free_floating.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/joint_pd_plus.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/target_ekf.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/impedance.cpp)
# Exposed so the no-allocation test compiles the same sources with EIGEN_RUNTIME_NO_MALLOC and
# assertions on.
set_property(GLOBAL PROPERTY TUMBLEGRASP_CONTROL_SOURCES ${TUMBLEGRASP_CONTROL_SOURCES})

tumblegrasp_add_component(control
  SOURCES ${TUMBLEGRASP_CONTROL_SOURCES}
  PUBLIC_DEPS tumblegrasp::dynamics tumblegrasp::synthesizer tumblegrasp::core)
