tumblegrasp_add_test(test_core
  SOURCES so3_test.cpp
  LIBS tumblegrasp::core Eigen3::Eigen
  LABELS core)
