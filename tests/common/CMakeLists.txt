# tumblegrasp_test_paths: the source and build roots for tests and benchmarks (test_paths.hpp), and
# tumblegrasp_use_test_paths(<target> [DATA_DIR <dir>]), which links it, includes test_paths.hpp in
# every C++ source of the target and defines TUMBLEGRASP_SOURCE_DIR, TUMBLEGRASP_TEST_DATA_DIR (the
# source directory's data/, or DATA_DIR) and TUMBLEGRASP_CLI_PATH as calls into it.
configure_file(test_paths.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/test_paths.cpp @ONLY)
add_library(tumblegrasp_test_paths STATIC ${CMAKE_CURRENT_BINARY_DIR}/test_paths.cpp)
target_include_directories(tumblegrasp_test_paths PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(tumblegrasp_test_paths PROPERTIES POSITION_INDEPENDENT_CODE ON)
set(TUMBLEGRASP_TEST_PATHS_HEADER ${CMAKE_CURRENT_SOURCE_DIR}/test_paths.hpp CACHE INTERNAL "")

function(tumblegrasp_use_test_paths target)
  cmake_parse_arguments(ARG "" "DATA_DIR" "" ${ARGN})
  if(NOT ARG_DATA_DIR)
    set(ARG_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
  endif()
  file(RELATIVE_PATH data_rel ${PROJECT_SOURCE_DIR} ${ARG_DATA_DIR})
  file(RELATIVE_PATH cli_rel ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/cli/tumblegrasp)
  target_link_libraries(${target} PRIVATE tumblegrasp_test_paths)
  target_compile_options(${target} PRIVATE
    "$<$<COMPILE_LANGUAGE:CXX>:SHELL:-include ${TUMBLEGRASP_TEST_PATHS_HEADER}>")
  target_compile_definitions(${target} PRIVATE
    "TUMBLEGRASP_SOURCE_DIR=::tumblegrasp::test_paths::source_dir()"
    "TUMBLEGRASP_TEST_DATA_DIR=::tumblegrasp::test_paths::source(\"${data_rel}\")"
    "TUMBLEGRASP_CLI_PATH=::tumblegrasp::test_paths::binary(\"${cli_rel}\")")
endfunction()
