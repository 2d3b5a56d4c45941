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
option(PCMPC_FUZZ "Build the libFuzzer targets (clang): coverage instrumentation everywhere" OFF)
# The Python module needs Debian's python3-dev, pybind11-dev and python3-numpy (scripts/setup.sh);
# not with the sanitizers or the fuzzers (Debian's interpreter is not instrumented).
option(PCMPC_PYTHON "Build the Python module pcmpc (pybind11)" ON)
if(PCMPC_SANITIZE OR PCMPC_FUZZ)
  set(PCMPC_PYTHON OFF)
endif()

add_compile_options(-Wall -Wextra -Wpedantic)
if(PCMPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PCMPC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PCMPC_FUZZ needs clang (configure with CC=clang CXX=clang++)")
  endif()
  # coverage for the code under test only: plugins are dlopen'ed and unloaded again, and libFuzzer
  # cannot follow an instrumented module that is unloaded; and none for header-only libraries
  set(PCMPC_FUZZ_COVERAGE_IGNORELIST ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/coverage-ignore.txt)
  set(PCMPC_FUZZ_COVERAGE_FLAGS -fsanitize-coverage-ignorelist=${PCMPC_FUZZ_COVERAGE_IGNORELIST})
endif()

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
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
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR};$ORIGIN/../..")
set(PCMPC_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/pcmpc/plugins)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PcmpcPlugin)
function(pcmpc_install_plugin target)
  install(TARGETS ${target} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/pcmpc/plugins)
endfunction()

add_subdirectory(framework)
add_subdirectory(plugins)
add_subdirectory(models)
add_subdirectory(examples/embed)

# What running pcmpc needs, without tests and benchmarks: the command and every plugin
# (scripts/main-job.sh builds this target: cmake --build build --target pcmpc-runtime).
get_property(PCMPC_PLUGIN_TARGETS GLOBAL PROPERTY PCMPC_PLUGIN_TARGETS)
add_custom_target(pcmpc-runtime)
add_dependencies(pcmpc-runtime pcmpc ${PCMPC_PLUGIN_TARGETS})

if(PCMPC_PYTHON)
  # Debian's interpreter, not one earlier on PATH (pyenv): the module is for /usr/bin/python3
  if(EXISTS /usr/bin/python3 AND NOT Python_EXECUTABLE)
    set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the module is built for")
  endif()
  find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  add_subdirectory(python)
endif()

if(PCMPC_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(PCMPC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# ---- installation: library, headers, command, plugins, CMake package
include(CMakePackageConfigHelpers)
install(TARGETS pcmpc_framework pcmpc EXPORT pcmpcTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Only the public SDK headers (framework/CMakeLists.txt, PCMPC_SDK_HEADERS): what a plugin author
# and an embedding user include; the out-of-tree test compiles each one alone against the install.
foreach(header ${PCMPC_SDK_HEADERS})
  get_filename_component(dir ${header} DIRECTORY)
  install(FILES framework/${header} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pcmpc/${dir})
endforeach()
install(FILES scripts/plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/pcmpc)
install(EXPORT pcmpcTargets NAMESPACE pcmpc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pcmpc)
configure_package_config_file(cmake/pcmpcConfig.cmake.in ${CMAKE_BINARY_DIR}/pcmpcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pcmpc)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/pcmpcConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/pcmpcConfig.cmake ${CMAKE_BINARY_DIR}/pcmpcConfigVersion.cmake cmake/PcmpcPlugin.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pcmpc)
