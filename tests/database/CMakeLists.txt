find_package(SQLite3 REQUIRED)

tumblegrasp_add_test(test_database_roundtrip SOURCES test_roundtrip.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
tumblegrasp_add_test(test_database_processes SOURCES test_processes.cpp
  LIBS tumblegrasp::database LABELS database)
tumblegrasp_add_test(test_database_corruption SOURCES test_corruption.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
tumblegrasp_add_test(test_database_maintenance SOURCES test_maintenance.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
# Reaches into database/src for the record's text encoding and the row checksum.
tumblegrasp_add_test(test_database_failure_record SOURCES test_failure_record.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
target_include_directories(test_database_failure_record PRIVATE ${PROJECT_SOURCE_DIR}/database/src)
