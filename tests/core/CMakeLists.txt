tumblegrasp_add_test(test_core
  SOURCES test_so3.cpp
  LIBS tumblegrasp::core Eigen3::Eigen
  LABELS core)
