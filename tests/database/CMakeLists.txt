find_package(SQLite3 REQUIRED)

tumblegrasp_add_test(database_roundtrip_test SOURCES test_roundtrip.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
tumblegrasp_add_test(database_processes_test SOURCES test_processes.cpp
  LIBS tumblegrasp::database LABELS database)
tumblegrasp_add_test(database_corruption_test SOURCES test_corruption.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
tumblegrasp_add_test(database_maintenance_test SOURCES test_maintenance.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
