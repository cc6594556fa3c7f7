# Online refinement: correctness against the outside re-check, fallbacks, and the real-time calls'
# proof (no wait, no allocation in the calling thread; built without NDEBUG as the other proofs).
tumblegrasp_add_test(test_online SOURCES test_refiner.cpp LIBS tumblegrasp::online tumblegrasp_test_recheck
  LABELS online)
target_compile_definitions(test_online PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(test_online PRIVATE -UNDEBUG)
