find_package(SUNDIALS REQUIRED)

tumblegrasp_add_test(test_dynamics
  SOURCES test_algorithms.cpp test_free_floating.cpp test_free_floating_core.cpp test_target.cpp test_payload.cpp test_urdf.cpp
  LIBS tumblegrasp::dynamics SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared
  LABELS dynamics)

# The no-allocation proof compiles the dynamics sources itself, without NDEBUG and with
# EIGEN_RUNTIME_NO_MALLOC, so Eigen's allocation assertions are live in every translation unit.
find_package(urdfdom REQUIRED)
add_executable(test_dynamics_no_allocation test_no_allocation.cpp ${TUMBLEGRASP_DYNAMICS_SOURCES})
target_include_directories(test_dynamics_no_allocation PRIVATE ${PROJECT_SOURCE_DIR}/dynamics/include)
target_link_libraries(test_dynamics_no_allocation PRIVATE Eigen3::Eigen tumblegrasp::core
  urdfdom::urdfdom_model SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared GTest::gtest GTest::gtest_main)
target_compile_definitions(test_dynamics_no_allocation PRIVATE EIGEN_RUNTIME_NO_MALLOC)
tumblegrasp_use_test_paths(test_dynamics_no_allocation)
target_compile_options(test_dynamics_no_allocation PRIVATE -UNDEBUG)
target_compile_features(test_dynamics_no_allocation PRIVATE cxx_std_20)
# Labelled like the other no-allocation proofs (component;realtime): through an include file, since
# gtest_discover_tests loses the list separator in PROPERTIES (see tumblegrasp_add_test).
gtest_discover_tests(test_dynamics_no_allocation DISCOVERY_TIMEOUT 60)
set(no_alloc_labels ${CMAKE_CURRENT_BINARY_DIR}/test_dynamics_no_allocation_labels.cmake)
file(WRITE ${no_alloc_labels}
     "foreach(t IN LISTS test_dynamics_no_allocation_TESTS)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"dynamics;realtime\")\nendforeach()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${no_alloc_labels})
