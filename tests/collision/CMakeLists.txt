tumblegrasp_add_test(test_collision
  SOURCES collision_test.cpp
  LIBS tumblegrasp::collision
  LABELS collision)
