tumblegrasp_add_test(test_collision
  SOURCES test_collision.cpp
  LIBS tumblegrasp::collision
  LABELS collision)
