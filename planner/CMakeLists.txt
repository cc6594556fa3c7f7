find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
# OMPL 1.5 (Debian's libompl-dev) exports variables, not a target: the seeds (src/ompl_seed.cpp) are
# the only user, and no OMPL header is reachable from the planner's public headers.
find_package(ompl 1.5 REQUIRED)

# The bundled models, default scenario and schemas are compiled in (see src/embedded_files.hpp).
set(embed_names chaser.urdf target.urdf default_scenario.yaml scenario.schema.json)
set(embed_files ${PROJECT_SOURCE_DIR}/models/chaser.urdf ${PROJECT_SOURCE_DIR}/models/target.urdf
                ${PROJECT_SOURCE_DIR}/models/default_scenario.yaml
                ${PROJECT_SOURCE_DIR}/schemas/scenario.schema.json)
set(embed_out ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cpp)
add_custom_command(OUTPUT ${embed_out}
  COMMAND ${CMAKE_COMMAND} "-DOUT=${embed_out}" "-DNAMES=${embed_names}" "-DFILES=${embed_files}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${embed_files} ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding default models and schemas" VERBATIM)

tumblegrasp_add_component(planner
  SOURCES src/scenario.cpp src/approach.cpp src/approach_layout.cpp src/approach_evaluate.cpp src/approach_guesses.cpp
          src/approach_hessian.cpp src/rigidization.cpp src/rigidization_layout.cpp src/rigidization_evaluate.cpp
          src/rigidization_hessian.cpp src/ipopt_solve.cpp src/tracking.cpp src/tracking_predictor.cpp src/plan.cpp src/plan_one.cpp src/maneuver.cpp
          src/ompl_seed.cpp
          src/scenario_fields.cpp src/ipopt_options.cpp src/recheck.cpp src/global_search.cpp
          ${embed_out}
  PUBLIC_DEPS tumblegrasp::dynamics tumblegrasp::collision tumblegrasp::synthesizer
  PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json PkgConfig::IPOPT ${OMPL_LIBRARIES})
target_include_directories(tumblegrasp_planner PRIVATE src)
target_include_directories(tumblegrasp_planner SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
# The AD-heavy approach evaluation is 30-40% slower at -O3 than at -O2 with GCC 12 (measured with
# bench_approach: derivatives 6.6 ms at -O3, 4.6 ms at -O2 even with assertions on), so Release builds
# compile it at -O2 (the later -O flag wins).
set_source_files_properties(src/approach.cpp src/approach_layout.cpp src/approach_evaluate.cpp src/approach_guesses.cpp
  src/approach_hessian.cpp PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Release>:-O2>")
set_source_files_properties(src/rigidization.cpp src/rigidization_layout.cpp src/rigidization_evaluate.cpp
  src/rigidization_hessian.cpp PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Release>:-O2>")
# valijson's json_pointer.hpp (std::string::replace with 1-char literals), inlined at -O3, trips
# GCC 12's false -Wrestrict (GCC bug 105329). The header is a system header already, but this
# middle-end warning is reported anyway, so it is switched off for this one file on GCC 12.
set_source_files_properties(src/scenario.cpp PROPERTIES COMPILE_OPTIONS
  "$<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>")
