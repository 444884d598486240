# The examples, built against an installed parvis (run by .ci/run):
#   cmake -S examples -B build/examples -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build/examples
cmake_minimum_required(VERSION 3.25)
project(parvis_examples CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(parvis 0.1 REQUIRED)
add_executable(managed_stereo managed_stereo.cc)
target_link_libraries(managed_stereo PRIVATE parvis::parvis)
