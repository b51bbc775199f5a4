# A project outside snakeik that uses the installed C++ core through find_package (run by .ci/run).
cmake_minimum_required(VERSION 3.18)
project(snakeik_consumer LANGUAGES CXX)
find_package(snakeik 0.3 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE snakeik::core)
