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
add_executable(test_synthesizer_c_api test_c_api.c)
set_target_properties(test_synthesizer_c_api PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_link_libraries(test_synthesizer_c_api PRIVATE tumblegrasp::synthesizer m)
target_compile_options(test_synthesizer_c_api PRIVATE -Wall -Wextra -Wpedantic)
add_test(NAME test_synthesizer_c_api COMMAND test_synthesizer_c_api)
set_tests_properties(test_synthesizer_c_api PROPERTIES LABELS "synthesizer" TIMEOUT 60)

# RealtimeSanitizer (clang >= 20, -fsanitize=realtime): the same hot calls inside a
# [[clang::nonblocking]] function; any allocation, lock or blocking call aborts. Built with clang
# directly (the project compiler is GCC) when a suitable clang is installed (Debian: clang-22 and
# libclang-rt-22-dev from bookworm-security); skipped otherwise.
find_program(TUMBLEGRASP_RTSAN_CXX NAMES clang++-22 clang++-21 clang++-20)
if(TUMBLEGRASP_RTSAN_CXX)
  get_target_property(eigen_includes Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  list(TRANSFORM eigen_includes PREPEND -isystem)  # third-party headers as system headers
  set(rtsan_bin ${CMAKE_CURRENT_BINARY_DIR}/test_synthesizer_rtsan)
  add_custom_command(OUTPUT ${rtsan_bin}
    COMMAND ${TUMBLEGRASP_RTSAN_CXX} -std=c++20 -O2 -g -fsanitize=realtime -Wno-function-effects
            -I${synth_dir}/include -I${PROJECT_SOURCE_DIR}/core/include ${eigen_includes}
            -I${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/rtsan_driver.cpp ${synth_sources} -o ${rtsan_bin}
    DEPENDS rtsan_driver.cpp test_support.hpp ${synth_sources}
    COMMENT "Building the RealtimeSanitizer driver with ${TUMBLEGRASP_RTSAN_CXX}"
    VERBATIM)
  add_custom_target(synthesizer_rtsan_driver ALL DEPENDS ${rtsan_bin})
  add_test(NAME test_synthesizer_rtsan COMMAND ${rtsan_bin})
  set_tests_properties(test_synthesizer_rtsan PROPERTIES LABELS "synthesizer;realtime" TIMEOUT 120)
  # The sanitizer must really be armed: an allocation in a nonblocking scope has to be reported.
  add_test(NAME test_synthesizer_rtsan_self_check COMMAND ${rtsan_bin} --self-check)
  set_tests_properties(test_synthesizer_rtsan_self_check PROPERTIES LABELS "synthesizer;realtime" TIMEOUT 60
    PASS_REGULAR_EXPRESSION "RealtimeSanitizer: unsafe-library-call")
else()
  message(STATUS "tumblegrasp: no clang >= 20 found, RealtimeSanitizer test skipped")
endif()
