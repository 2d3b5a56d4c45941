# A model plugin built out of tree against an installed pcmpc:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<pcmpc prefix> && cmake --build build
#   PCMPC_PLUGIN_PATH=build/plugins <pcmpc prefix>/bin/pcmpc run hierarchy.json -o out
cmake_minimum_required(VERSION 3.25)
project(pcmpc_pendulum_plugin LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(pcmpc REQUIRED)
pcmpc_add_plugin(NAME pendulum FAMILY model SOURCES pendulum.cpp)
