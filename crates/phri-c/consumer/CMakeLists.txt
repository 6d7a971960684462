# An out-of-tree project using the installed phri library through its CMake package:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<phri's install prefix> && cmake --build build
cmake_minimum_required(VERSION 3.16)
project(phri_consumer LANGUAGES C CXX)

find_package(phri 0.1 CONFIG REQUIRED)
message(STATUS "phri ${phri_VERSION} from ${phri_DIR}")

add_executable(consumer_c consumer.c)
set_target_properties(consumer_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_link_libraries(consumer_c PRIVATE phri::phri m)

add_executable(consumer_cpp consumer.cpp)
set_target_properties(consumer_cpp PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(consumer_cpp PRIVATE phri::phri)

# The same C++ program linked with the static library (no runtime dependency on libphri).
add_executable(consumer_cpp_static consumer.cpp)
set_target_properties(consumer_cpp_static PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(consumer_cpp_static PRIVATE phri::phri_static)
