# SQLite store of planned entries: schema, writer, reader -> synthesizer Table, merge, validate,
# export, diff. Depends on the synthesizer (public) and SQLite (private) only.
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)  # the failure_record column's JSON

# The DDL is compiled in (see cmake/embed_sql.cmake).
set(schema_in ${PROJECT_SOURCE_DIR}/schemas/database.sql)
set(schema_out ${CMAKE_CURRENT_BINARY_DIR}/schema_sql.cpp)
add_custom_command(OUTPUT ${schema_out}
  COMMAND ${CMAKE_COMMAND} "-DIN=${schema_in}" "-DOUT=${schema_out}" -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_sql.cmake
  DEPENDS ${schema_in} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_sql.cmake
  COMMENT "Embedding schemas/database.sql")

# Code version recorded in every database: regenerated at each build, rewritten only on change.
set(version_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(version_header ${version_dir}/tumblegrasp_database_version.hpp)
add_custom_target(tumblegrasp_database_version
  COMMAND ${CMAKE_COMMAND} "-DSRC=${PROJECT_SOURCE_DIR}" "-DOUT=${version_header}" "-DVERSION=${PROJECT_VERSION}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${version_header}
  COMMENT "Recording the code version")

set(TUMBLEGRASP_DATABASE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/sqlite.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/codec.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/failure_record_json.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/entry_checks.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/metadata.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/writer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/reader.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/maintenance.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/write_target.cpp)
# Exposed for the libFuzzer build (tests/fuzz), which compiles the same sources with clang.
set_property(GLOBAL PROPERTY TUMBLEGRASP_DATABASE_SOURCES ${TUMBLEGRASP_DATABASE_SOURCES})

tumblegrasp_add_component(database
  SOURCES ${TUMBLEGRASP_DATABASE_SOURCES} ${schema_out}
  PUBLIC_DEPS tumblegrasp::synthesizer
  PRIVATE_DEPS SQLite::SQLite3 nlohmann_json::nlohmann_json)
add_dependencies(tumblegrasp_database tumblegrasp_database_version)
target_include_directories(tumblegrasp_database PRIVATE src ${version_dir})
