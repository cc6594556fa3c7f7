# libFuzzer on the database, scenario and URDF loaders, time- or run-boxed in ctest. The main build uses GCC, so the fuzzer is
# an ExternalProject configured with Debian's clang-14 (install-deps: clang-14, libclang-rt-14-dev).
option(TUMBLEGRASP_FUZZ "Build and run the libFuzzer tests (clang-14)" ON)
if(NOT TUMBLEGRASP_FUZZ)
  return()
endif()
find_program(TUMBLEGRASP_FUZZ_CXX NAMES clang++-14)
if(NOT TUMBLEGRASP_FUZZ_CXX)
  message(WARNING "clang++-14 not found: the database fuzz test is not built (scripts/install-deps.sh installs it)")
  return()
endif()
set(TUMBLEGRASP_FUZZ_SECONDS 45 CACHE STRING "Wall-clock budget of the database fuzz test (s)")

find_package(SQLite3 REQUIRED)
include(ExternalProject)
get_property(synthesizer_sources GLOBAL PROPERTY TUMBLEGRASP_SYNTHESIZER_SOURCES)
get_property(database_sources GLOBAL PROPERTY TUMBLEGRASP_DATABASE_SOURCES)
string(REPLACE ";" "|" synthesizer_sources "${synthesizer_sources}")
string(REPLACE ";" "|" database_sources "${database_sources}")
string(REPLACE ";" "|" dynamics_sources "${TUMBLEGRASP_DYNAMICS_SOURCES}")
# The scenario fuzzer links the planner's other objects from the main build (clang/CMakeLists.txt).
set(planner_archives "$<TARGET_FILE:tumblegrasp_planner>|$<TARGET_FILE:tumblegrasp_collision>|$<TARGET_FILE:tumblegrasp_synthesizer>")
set(fuzz_dir ${CMAKE_CURRENT_BINARY_DIR}/clang)
ExternalProject_Add(database_fuzz_build
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/clang
  BINARY_DIR ${fuzz_dir}
  LIST_SEPARATOR |
  CMAKE_ARGS -DCMAKE_CXX_COMPILER=${TUMBLEGRASP_FUZZ_CXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
             -DTUMBLEGRASP_SOURCE_DIR=${PROJECT_SOURCE_DIR}
             -DSYNTHESIZER_SOURCES=${synthesizer_sources}
             -DDATABASE_SOURCES=${database_sources}
             -DDATABASE_SCHEMA_CPP=${PROJECT_BINARY_DIR}/database/schema_sql.cpp
             -DDATABASE_GENERATED_DIR=${PROJECT_BINARY_DIR}/database/generated
             -DDYNAMICS_SOURCES=${dynamics_sources}
             -DPLANNER_EMBEDDED_CPP=${PROJECT_BINARY_DIR}/planner/embedded_files.cpp
             -DPLANNER_ARCHIVES=${planner_archives}
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  USES_TERMINAL_BUILD OFF)
# The generated schema source and version header come from the main build's database target.
add_dependencies(database_fuzz_build tumblegrasp_database tumblegrasp_planner tumblegrasp_collision tumblegrasp_synthesizer)

add_executable(database_fuzz_corpus make_corpus.cpp)
target_link_libraries(database_fuzz_corpus PRIVATE tumblegrasp::database SQLite::SQLite3)
tumblegrasp_set_warnings(database_fuzz_corpus)

set(seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds)
set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus)
set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
file(MAKE_DIRECTORY ${work} ${artifacts})
add_test(NAME database_fuzz_seed_corpus COMMAND database_fuzz_corpus ${seeds})
set_tests_properties(database_fuzz_seed_corpus PROPERTIES FIXTURES_SETUP database_fuzz_seeds LABELS "database;fuzz")
add_test(NAME database_fuzz_loader
  COMMAND ${fuzz_dir}/fuzz_database_loader -max_total_time=${TUMBLEGRASP_FUZZ_SECONDS} -timeout=20
          -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix=${artifacts}/ ${work} ${seeds})
set_tests_properties(database_fuzz_loader PROPERTIES FIXTURES_REQUIRED database_fuzz_seeds
                     LABELS "database;fuzz" TIMEOUT 300)

# The scenario (YAML -> schema -> scenario -> models) and URDF loaders: a fixed number of runs each
# (TUMBLEGRASP_FUZZ_RUNS_*), seeded with the project's own files, the working corpus in a temporary
# directory of each run (tests/fuzz/run_fuzzer.sh); a crash, a sanitizer report, a leak or a hang
# fails the test and leaves its input in artifacts/.
set(TUMBLEGRASP_FUZZ_RUNS_SCENARIO 3000 CACHE STRING "Executions of the scenario loader fuzz test")
set(TUMBLEGRASP_FUZZ_RUNS_URDF 20000 CACHE STRING "Executions of the URDF loader fuzz test")
set(scenario_seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds_scenario)
set(urdf_seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds_urdf)
# regressions/: inputs the fuzzers once crashed on, replayed first in every run (e.g. a scenario
# with two planner.solver maps: the schema saw one, the field reader the other, and yaml-cpp's
# conversion exception escaped parse_scenario; a key twice in one mapping, read as an empty
# 3-vector; a malformed UTF-8 sequence in a length-bounded string, on which valijson reads past a table).
file(GLOB scenario_seed_files ${PROJECT_SOURCE_DIR}/models/*.yaml ${PROJECT_SOURCE_DIR}/tests/cli/data/*.yaml
     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/scenario_*.yaml)
file(GLOB urdf_seed_files ${PROJECT_SOURCE_DIR}/models/*.urdf ${PROJECT_SOURCE_DIR}/tests/dynamics/data/*.urdf)
file(COPY ${scenario_seed_files} DESTINATION ${scenario_seeds})
file(COPY ${urdf_seed_files} DESTINATION ${urdf_seeds})
foreach(target scenario urdf)
  string(TOUPPER ${target} upper)
  add_test(NAME ${target}_fuzz_loader
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh ${fuzz_dir}/fuzz_${target}_loader ${CMAKE_CURRENT_BINARY_DIR}/seeds_${target}
            ${artifacts} -runs=${TUMBLEGRASP_FUZZ_RUNS_${upper}} -max_total_time=240 -timeout=20 -rss_limit_mb=2048)
  set_tests_properties(${target}_fuzz_loader PROPERTIES LABELS "fuzz" TIMEOUT 300
                       ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_suppressions.txt")
endforeach()
