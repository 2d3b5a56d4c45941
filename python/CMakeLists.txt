# The Python module (docs/python.md): the extension pcmpc._core (pybind11, src/module.cpp) and the
# package python/pcmpc. In the build tree the package is build/python/pcmpc (PYTHONPATH=build/python);
# `cmake --install` puts it into <prefix>/lib/python3.X/dist-packages, on Debian's /usr/bin/python3
# path for the prefix /usr/local.
find_package(pybind11 2.6 CONFIG REQUIRED)
set(PCMPC_PYTHON_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "")
set(PCMPC_PYTHON_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/python3.${Python_VERSION_MINOR}/dist-packages
    CACHE STRING "where cmake --install puts the Python package (relative to the prefix)")

pybind11_add_module(pcmpc_python MODULE NO_EXTRAS src/module.cpp)  # NO_EXTRAS: no LTO (a link of minutes)
set_target_properties(pcmpc_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${PCMPC_PYTHON_DIR}/pcmpc
                                              INSTALL_RPATH "$ORIGIN/../../..")
target_link_libraries(pcmpc_python PRIVATE pcmpc_framework)

# the package's Python files, and the figures of `pcmpc plot` (one script, scripts/plot.py)
configure_file(pcmpc/__init__.py ${PCMPC_PYTHON_DIR}/pcmpc/__init__.py COPYONLY)
configure_file(${PROJECT_SOURCE_DIR}/scripts/plot.py ${PCMPC_PYTHON_DIR}/pcmpc/_plot.py COPYONLY)
add_dependencies(pcmpc-runtime pcmpc_python)

install(TARGETS pcmpc_python LIBRARY DESTINATION ${PCMPC_PYTHON_INSTALL_DIR}/pcmpc)
install(FILES pcmpc/__init__.py DESTINATION ${PCMPC_PYTHON_INSTALL_DIR}/pcmpc)
install(FILES ${PROJECT_SOURCE_DIR}/scripts/plot.py DESTINATION ${PCMPC_PYTHON_INSTALL_DIR}/pcmpc RENAME _plot.py)
