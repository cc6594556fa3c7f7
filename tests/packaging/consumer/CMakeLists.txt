# A downstream project built against an installed tumblegrasp (see ../CMakeLists.txt): a C++
# consumer of the libraries and a C consumer of the C ABI (tumblegrasp_c.h compiled as C).
cmake_minimum_required(VERSION 3.22)
project(tumblegrasp_consumer LANGUAGES C CXX)
find_package(tumblegrasp 0.1 REQUIRED COMPONENTS dynamics planner synthesizer)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE tumblegrasp::planner tumblegrasp::dynamics tumblegrasp::synthesizer)

add_executable(c_consumer c_consumer.c)
set_target_properties(c_consumer PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(c_consumer PRIVATE -Wall -Wextra -pedantic -Werror)
target_link_libraries(c_consumer PRIVATE tumblegrasp::synthesizer m)
