# The Python module `tumblegrasp` (docs/python.md): a package directory with the pybind11
# extension `_core`, its `__init__.py`, the hand-written stub `__init__.pyi` and `py.typed`.
# In the build tree the package is assembled in ${CMAKE_CURRENT_BINARY_DIR}/tumblegrasp, so
# PYTHONPATH=<build dir>/python imports it; `cmake --install` puts it under
# <prefix>/${TUMBLEGRASP_PYTHON_INSTALL_DIR}. Its tests are in tests/python (ctest label python).
option(TUMBLEGRASP_PYTHON "Build the Python module (pybind11)" ON)
if(NOT TUMBLEGRASP_PYTHON)
  return()
endif()

# The system interpreter (Debian's /usr/bin/python3, whose numpy and pytest the packages install)
# unless Python_EXECUTABLE is given: a python3 earlier in PATH (pyenv, conda) would lack them.
if(NOT Python_EXECUTABLE)
  find_program(Python_EXECUTABLE NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
endif()
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG REQUIRED)

set(TUMBLEGRASP_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages"
    CACHE STRING "Where `cmake --install` puts the tumblegrasp package, relative to the prefix")

pybind11_add_module(tumblegrasp_python MODULE
  src/module.cpp src/convert.cpp src/database.cpp src/entry.cpp src/scenario.cpp src/simulate.cpp)
target_link_libraries(tumblegrasp_python PRIVATE tumblegrasp::database tumblegrasp::planner tumblegrasp::simulation
                                                 tumblegrasp::synthesizer tumblegrasp::dynamics tumblegrasp::core)
target_compile_features(tumblegrasp_python PRIVATE cxx_std_20)
set(package_dir ${CMAKE_CURRENT_BINARY_DIR}/tumblegrasp)
set_target_properties(tumblegrasp_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${package_dir})
tumblegrasp_set_warnings(tumblegrasp_python)

# The pure-Python files next to the extension (copied at build time, so edits are picked up).
set(package_files tumblegrasp/__init__.py tumblegrasp/__init__.pyi tumblegrasp/py.typed)
foreach(f IN LISTS package_files)
  add_custom_command(TARGET tumblegrasp_python POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${CMAKE_CURRENT_BINARY_DIR}/${f}
    VERBATIM)
endforeach()

install(TARGETS tumblegrasp_python LIBRARY DESTINATION ${TUMBLEGRASP_PYTHON_INSTALL_DIR}/tumblegrasp)
install(FILES ${package_files} DESTINATION ${TUMBLEGRASP_PYTHON_INSTALL_DIR}/tumblegrasp)
