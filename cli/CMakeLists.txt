find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Git QUIET)

# tumblegrasp --version: the git revision is read at every build into one small generated source
# (cli/version/git_revision.cmake), rewritten only when it changes; nothing else depends on it.
set(tumblegrasp_version_cpp ${CMAKE_CURRENT_BINARY_DIR}/version/version.cpp)
add_custom_target(tumblegrasp_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DIN=${CMAKE_CURRENT_SOURCE_DIR}/version/version.cpp.in -DOUT=${tumblegrasp_version_cpp}
          "-DGIT_EXECUTABLE=${GIT_EXECUTABLE}" -P ${CMAKE_CURRENT_SOURCE_DIR}/version/git_revision.cmake
  BYPRODUCTS ${tumblegrasp_version_cpp}
  COMMENT "tumblegrasp: git revision for --version" VERBATIM)

add_executable(tumblegrasp src/main.cpp src/cmd_model.cpp src/cmd_db.cpp src/cmd_db_export.cpp src/cmd_lookup.cpp src/cmd_plan_one.cpp
                           src/cmd_simulate.cpp src/cmd_generate.cpp src/cmd_db_grid.cpp
                           src/distances.cpp ${tumblegrasp_version_cpp})
target_link_libraries(tumblegrasp PRIVATE tumblegrasp::generator tumblegrasp::planner tumblegrasp::online tumblegrasp::simulation tumblegrasp::dynamics tumblegrasp::database
                                          tumblegrasp::synthesizer CLI11::CLI11
                                          nlohmann_json::nlohmann_json)
# generator/src for its internal test_hooks.hpp only (the workers' test faults; docs/design.md).
target_include_directories(tumblegrasp PRIVATE ${PROJECT_SOURCE_DIR}/generator/src)
target_compile_features(tumblegrasp PRIVATE cxx_std_20)
add_dependencies(tumblegrasp tumblegrasp_version)
tumblegrasp_set_warnings(tumblegrasp)
install(TARGETS tumblegrasp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
