find_package(GTest REQUIRED)
include(GoogleTest)

# tumblegrasp_add_test(<name> SOURCES ... LIBS ... [LABELS ...] [TIMEOUT s])
function(tumblegrasp_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  tumblegrasp_use_test_paths(${name})
  tumblegrasp_set_warnings(${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${ARG_TIMEOUT})
  # Labels: gtest_discover_tests loses list separators in PROPERTIES, so label the discovered tests
  # (listed in ${name}_TESTS by the discovery file) from an include file that runs after it.
  if(ARG_LABELS)
    set(label_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${label_file}
         "foreach(t IN LISTS ${name}_TESTS)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${ARG_LABELS}\")\nendforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_file})
  endif()
endfunction()

# The outside re-check of stored entries (tests/common/entry_recheck.hpp), shared by the planner's
# end-to-end tests and the CLI tests: database Reader, dynamics, the synthesizer's evaluation and
# the planner's scenario and camera_view only.
if(TARGET tumblegrasp::planner AND TARGET tumblegrasp::database)
  add_library(tumblegrasp_test_recheck STATIC common/entry_recheck.cpp)
  target_link_libraries(tumblegrasp_test_recheck PUBLIC tumblegrasp::planner tumblegrasp::database)
  tumblegrasp_set_warnings(tumblegrasp_test_recheck)
endif()

foreach(component core dynamics collision models synthesizer database planner online generator control simulation cli python packaging fuzz slurm)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()

# The sources' style (label "style"): every tracked C/C++ file as .clang-format says
# (scripts/check_format.sh; skipped without clang-format 14), and no product file or function over
# the size limits of docs/design.md, "Rooms of the right size" (scripts/check_sizes.py).
add_test(NAME style_format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_format.sh)
set_tests_properties(style_format PROPERTIES LABELS style SKIP_RETURN_CODE 77)
add_test(NAME style_sizes COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_sizes.py ${PROJECT_SOURCE_DIR})
set_tests_properties(style_sizes PROPERTIES LABELS style)
