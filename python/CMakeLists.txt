# The Python library: the _eyeray extension (pybind11) and the eyeray package, assembled in
# build/python (put it on PYTHONPATH), for Debian's python3 and numpy (docs/python.md).
if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)
pybind11_add_module(_eyeray _eyeray.cpp)
target_link_libraries(_eyeray PRIVATE eyeray TBB::tbb)
set_target_properties(_eyeray PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/eyeray)
configure_file(eyeray/__init__.py ${CMAKE_BINARY_DIR}/python/eyeray/__init__.py COPYONLY)

if(EYERAY_BUILD_TESTS)
  # pytest (Debian's python3-pytest) over python/tests, against the built package and CLI.
  add_test(NAME Python.pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.pytest PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;EYERAY_CLI=$<TARGET_FILE:eyeray_cli>;EYERAY_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 900)
endif()
