# A downstream project built against an installed tumblegrasp (see ../CMakeLists.txt).
cmake_minimum_required(VERSION 3.22)
project(tumblegrasp_consumer LANGUAGES CXX)
find_package(tumblegrasp 0.1 REQUIRED COMPONENTS dynamics planner synthesizer)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE tumblegrasp::planner tumblegrasp::dynamics tumblegrasp::synthesizer)
