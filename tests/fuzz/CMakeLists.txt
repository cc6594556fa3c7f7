# libFuzzer on the database loader, time-boxed in ctest. The main build uses GCC, so the fuzzer is
# an ExternalProject configured with Debian's clang-14 (install-deps: clang-14, libclang-rt-14-dev).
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
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  USES_TERMINAL_BUILD OFF)
# The generated schema source and version header come from the main build's database target.
add_dependencies(database_fuzz_build tumblegrasp_database)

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
