find_package(SQLite3 REQUIRED)

tumblegrasp_add_test(database_roundtrip_test SOURCES test_roundtrip.cpp
  LIBS tumblegrasp::database SQLite::SQLite3 LABELS database)
