tumblegrasp_add_test(test_control
  SOURCES test_free_floating.cpp test_joint_pd_plus.cpp test_target_ekf.cpp test_impedance.cpp
  LIBS tumblegrasp::control tumblegrasp::simulation
  LABELS control)

# The no-allocation proof compiles the control sources and the dynamics sources they call (the
# evaluation core) itself, without NDEBUG and with EIGEN_RUNTIME_NO_MALLOC (like
# tests/synthesizer/test_realtime and tests/dynamics' test_dynamics_no_allocation).
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)
get_property(control_sources GLOBAL PROPERTY TUMBLEGRASP_CONTROL_SOURCES)
add_executable(test_control_realtime test_realtime.cpp ${control_sources} ${TUMBLEGRASP_DYNAMICS_SOURCES})
target_include_directories(test_control_realtime PRIVATE ${PROJECT_SOURCE_DIR}/control/include
                                                         ${PROJECT_SOURCE_DIR}/dynamics/include)
target_link_libraries(test_control_realtime PRIVATE Eigen3::Eigen tumblegrasp::core tumblegrasp::synthesizer
                      urdfdom::urdfdom_model console_bridge::console_bridge GTest::gtest GTest::gtest_main)
target_compile_definitions(test_control_realtime PRIVATE EIGEN_RUNTIME_NO_MALLOC)
tumblegrasp_use_test_paths(test_control_realtime)
target_compile_options(test_control_realtime PRIVATE -UNDEBUG)
target_compile_features(test_control_realtime PRIVATE cxx_std_20)
tumblegrasp_set_warnings(test_control_realtime)
gtest_discover_tests(test_control_realtime DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "control;realtime")
