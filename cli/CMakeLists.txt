find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

add_executable(tumblegrasp src/main.cpp src/cmd_model.cpp src/cmd_db.cpp src/cmd_db_export.cpp src/cmd_lookup.cpp src/cmd_plan_one.cpp
                           src/cmd_simulate.cpp src/cmd_generate.cpp src/cmd_db_grid.cpp
                           src/distances.cpp)
target_link_libraries(tumblegrasp PRIVATE tumblegrasp::generator tumblegrasp::planner tumblegrasp::simulation tumblegrasp::dynamics tumblegrasp::database
                                          tumblegrasp::synthesizer CLI11::CLI11
                                          nlohmann_json::nlohmann_json)
target_compile_features(tumblegrasp PRIVATE cxx_std_20)
tumblegrasp_set_warnings(tumblegrasp)
install(TARGETS tumblegrasp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
