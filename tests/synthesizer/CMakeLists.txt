tumblegrasp_add_test(test_synthesizer
  SOURCES test_bspline.cpp test_sampled_reference.cpp test_rigidization.cpp test_table.cpp
  LIBS tumblegrasp::synthesizer
  LABELS synthesizer)

# Real-time proof: the synthesizer sources compiled into the test itself with Eigen's run-time
# malloc check and assertions on, whatever the build type, so the proof never depends on how the
# library happened to be built.
get_property(synth_sources GLOBAL PROPERTY TUMBLEGRASP_SYNTHESIZER_SOURCES)
get_property(synth_dir GLOBAL PROPERTY TUMBLEGRASP_SYNTHESIZER_SOURCE_DIR)
tumblegrasp_add_test(test_synthesizer_realtime
  SOURCES test_realtime.cpp ${synth_sources}
  LIBS Eigen3::Eigen tumblegrasp::core
  LABELS synthesizer realtime)
target_include_directories(test_synthesizer_realtime PRIVATE ${synth_dir}/include)
target_compile_definitions(test_synthesizer_realtime PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(test_synthesizer_realtime PRIVATE -UNDEBUG)

# The C ABI from a program compiled as C.
add_executable(test_synthesizer_c_api c_api_test.c)
set_target_properties(test_synthesizer_c_api PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_link_libraries(test_synthesizer_c_api PRIVATE tumblegrasp::synthesizer m)
target_compile_options(test_synthesizer_c_api PRIVATE -Wall -Wextra -Wpedantic)
add_test(NAME test_synthesizer_c_api COMMAND test_synthesizer_c_api)
set_tests_properties(test_synthesizer_c_api PROPERTIES LABELS "synthesizer" TIMEOUT 60)
