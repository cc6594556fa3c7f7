find_package(SQLite3 REQUIRED)

tumblegrasp_add_test(database_roundtrip_test SOURCES test_roundtrip.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
tumblegrasp_add_test(database_processes_test SOURCES test_processes.cpp
  LIBS tumblegrasp::database LABELS database)
tumblegrasp_add_test(database_corruption_test SOURCES test_corruption.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
tumblegrasp_add_test(database_maintenance_test SOURCES test_maintenance.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
# Reaches into database/src for the record's text encoding and the row checksum.
tumblegrasp_add_test(database_failure_record_test SOURCES test_failure_record.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
target_include_directories(database_failure_record_test PRIVATE ${PROJECT_SOURCE_DIR}/database/src)
