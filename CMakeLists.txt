cmake_minimum_required(VERSION 3.25)
project(pcmpc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PCMPC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PCMPC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PCMPC_BUILD_BENCH "Build the Google Benchmark programs" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
if(PCMPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# GLPK: no CMake package in Debian 12.
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY glpk REQUIRED)
add_library(pcmpc_glpk INTERFACE)
target_include_directories(pcmpc_glpk SYSTEM INTERFACE ${GLPK_INCLUDE_DIR})
target_link_libraries(pcmpc_glpk INTERFACE ${GLPK_LIBRARY})

# cddlib: link -lcdd alone (cddlib.pc also links -lcddgmp, which exports the same symbols).
find_path(CDD_INCLUDE_DIR cddlib/cdd.h REQUIRED)
find_library(CDD_LIBRARY cdd REQUIRED)
add_library(pcmpc_cdd INTERFACE)
target_include_directories(pcmpc_cdd SYSTEM INTERFACE ${CDD_INCLUDE_DIR})
target_link_libraries(pcmpc_cdd INTERFACE ${CDD_LIBRARY})

find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(SUNDIALS 6 REQUIRED COMPONENTS cvodes)

set(PCMPC_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/plugins)
include(GNUInstallDirs)
set(PCMPC_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/pcmpc/plugins)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PcmpcPlugin)

add_subdirectory(framework)
add_subdirectory(plugins)
add_subdirectory(models)

if(PCMPC_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(PCMPC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
