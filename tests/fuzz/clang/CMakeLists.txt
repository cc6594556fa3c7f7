# The libFuzzer build (clang, -fsanitize=fuzzer,address,undefined) of the database loader. Built
# as an ExternalProject of the main (GCC) build by tests/fuzz/CMakeLists.txt; compiles the
# database and synthesizer sources itself so every line the fuzzer reaches is instrumented.
cmake_minimum_required(VERSION 3.22)
project(tumblegrasp_fuzz LANGUAGES CXX)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)

set(sanitizers -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_executable(fuzz_database_loader ${TUMBLEGRASP_SOURCE_DIR}/tests/fuzz/fuzz_database_loader.cpp
                                    ${SYNTHESIZER_SOURCES} ${DATABASE_SOURCES} ${DATABASE_SCHEMA_CPP})
target_include_directories(fuzz_database_loader PRIVATE
  ${TUMBLEGRASP_SOURCE_DIR}/core/include ${TUMBLEGRASP_SOURCE_DIR}/synthesizer/include
  ${TUMBLEGRASP_SOURCE_DIR}/synthesizer/src ${TUMBLEGRASP_SOURCE_DIR}/database/include
  ${TUMBLEGRASP_SOURCE_DIR}/database/src ${DATABASE_GENERATED_DIR})
target_compile_features(fuzz_database_loader PRIVATE cxx_std_20)
target_compile_options(fuzz_database_loader PRIVATE ${sanitizers} -g -O1)
target_link_options(fuzz_database_loader PRIVATE ${sanitizers})
target_link_libraries(fuzz_database_loader PRIVATE Eigen3::Eigen SQLite::SQLite3)
