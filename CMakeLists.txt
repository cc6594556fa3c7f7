cmake_minimum_required(VERSION 3.22)
project(tumblegrasp VERSION 0.1.0 DESCRIPTION "Motion planning and real-time synthesis for grasping a tumbling satellite"
        LANGUAGES C CXX)

option(BUILD_TESTING "Build the test suite" ON)
option(BUILD_BENCHMARKS "Build the Google Benchmark programs in bench/" ON)
option(BUILD_EXAMPLES "Build the example programs in examples/" ON)
option(TUMBLEGRASP_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(TumblegraspTargets)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(core)
add_subdirectory(dynamics)
add_subdirectory(collision)
add_subdirectory(synthesizer)
add_subdirectory(database)
add_subdirectory(planner)
add_subdirectory(online)
add_subdirectory(generator)
add_subdirectory(control)
add_subdirectory(simulation)
add_subdirectory(python)
add_subdirectory(cli)

install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tumblegrasp/models)
install(DIRECTORY schemas/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tumblegrasp/schemas)

if(BUILD_TESTING OR BUILD_BENCHMARKS)
  add_subdirectory(tests/common)  # the trees' paths for tests and benchmarks (test_paths.hpp)
endif()
if(BUILD_TESTING)
  include(CTest)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# Package export: find_package(tumblegrasp) from the install tree.
configure_package_config_file(cmake/tumblegraspConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/tumblegraspConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tumblegrasp)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tumblegraspConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tumblegraspConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/tumblegraspConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tumblegrasp)
