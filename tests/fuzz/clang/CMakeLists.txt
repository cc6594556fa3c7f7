# The libFuzzer build (clang, -fsanitize=fuzzer,address,undefined) of the database loader. Built
# as an ExternalProject of the main (GCC) build by tests/fuzz/CMakeLists.txt; compiles the
# database and synthesizer sources itself so every line the fuzzer reaches is instrumented.
cmake_minimum_required(VERSION 3.22)
project(tumblegrasp_fuzz LANGUAGES CXX)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)  # the database's failure_record column

set(sanitizers -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_executable(fuzz_database_loader ${TUMBLEGRASP_SOURCE_DIR}/tests/fuzz/fuzz_database_loader.cpp
                                    ${SYNTHESIZER_SOURCES} ${DATABASE_SOURCES} ${DATABASE_SCHEMA_CPP})
target_include_directories(fuzz_database_loader PRIVATE
  ${TUMBLEGRASP_SOURCE_DIR}/core/include ${TUMBLEGRASP_SOURCE_DIR}/synthesizer/include
  ${TUMBLEGRASP_SOURCE_DIR}/synthesizer/src ${TUMBLEGRASP_SOURCE_DIR}/database/include
  ${TUMBLEGRASP_SOURCE_DIR}/database/src ${DATABASE_GENERATED_DIR})
target_compile_features(fuzz_database_loader PRIVATE cxx_std_20)
target_compile_options(fuzz_database_loader PRIVATE ${sanitizers} -g -O1)
target_link_options(fuzz_database_loader PRIVATE ${sanitizers})
target_link_libraries(fuzz_database_loader PRIVATE Eigen3::Eigen SQLite::SQLite3 nlohmann_json::nlohmann_json)

# The URDF loader: the dynamics sources compiled here, instrumented whole.
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)
add_executable(fuzz_urdf_loader ${TUMBLEGRASP_SOURCE_DIR}/tests/fuzz/fuzz_urdf_loader.cpp ${DYNAMICS_SOURCES})
target_include_directories(fuzz_urdf_loader PRIVATE ${TUMBLEGRASP_SOURCE_DIR}/core/include
                                                    ${TUMBLEGRASP_SOURCE_DIR}/dynamics/include)
target_compile_features(fuzz_urdf_loader PRIVATE cxx_std_20)
target_compile_options(fuzz_urdf_loader PRIVATE ${sanitizers} -g -O1)
target_link_options(fuzz_urdf_loader PRIVATE ${sanitizers})
target_link_libraries(fuzz_urdf_loader PRIVATE Eigen3::Eigen urdfdom::urdfdom_model console_bridge::console_bridge)

# The scenario loader: scenario.cpp (YAML, schema, fields, models) and the dynamics sources
# compiled and instrumented here; the rest of the planner (Ipopt option checks, the collision
# model) comes from the main build's static libraries, uninstrumented (same libstdc++ ABI). The
# objects here define every symbol of scenario.cpp and of the dynamics sources, so those archive
# members are never linked twice.
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(ompl 1.5 REQUIRED)
find_package(fcl 0.7 REQUIRED)
add_executable(fuzz_scenario_loader ${TUMBLEGRASP_SOURCE_DIR}/tests/fuzz/fuzz_scenario_loader.cpp
                                    ${TUMBLEGRASP_SOURCE_DIR}/planner/src/scenario.cpp ${PLANNER_EMBEDDED_CPP}
                                    ${DYNAMICS_SOURCES})
target_include_directories(fuzz_scenario_loader PRIVATE
  ${TUMBLEGRASP_SOURCE_DIR}/core/include ${TUMBLEGRASP_SOURCE_DIR}/dynamics/include
  ${TUMBLEGRASP_SOURCE_DIR}/collision/include ${TUMBLEGRASP_SOURCE_DIR}/synthesizer/include
  ${TUMBLEGRASP_SOURCE_DIR}/planner/include ${TUMBLEGRASP_SOURCE_DIR}/planner/src)
target_compile_definitions(fuzz_scenario_loader PRIVATE TUMBLEGRASP_SOURCE_DIR="${TUMBLEGRASP_SOURCE_DIR}")
target_compile_features(fuzz_scenario_loader PRIVATE cxx_std_20)
target_compile_options(fuzz_scenario_loader PRIVATE ${sanitizers} -g -O1)
target_link_options(fuzz_scenario_loader PRIVATE ${sanitizers})
target_link_libraries(fuzz_scenario_loader PRIVATE ${PLANNER_ARCHIVES} Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json
                      PkgConfig::IPOPT ${OMPL_LIBRARIES} fcl urdfdom::urdfdom_model console_bridge::console_bridge)
