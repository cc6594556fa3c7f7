# The Python module's tests (pytest, label python): every binding against the C++ result it wraps
# (the CLI built in this tree), bad input, the example and the 3D replay. Each case is one pytest
# run on named files, so pytest never finds no test (its exit code 5 would fail the case).
if(NOT TARGET tumblegrasp_python)
  return()
endif()
set(python_env
  "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
  "TUMBLEGRASP_CLI=$<TARGET_FILE:tumblegrasp>"
  "TUMBLEGRASP_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "MPLBACKEND=Agg")
# python_<name> runs pytest on test_<name>.py.
foreach(name bindings planning replay example)
  add_test(NAME python_${name}
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider -x
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py)
  set_tests_properties(python_${name} PROPERTIES LABELS python ENVIRONMENT "${python_env}" TIMEOUT 600)
endforeach()
