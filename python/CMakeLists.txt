# The Python module `tripod` (python/README.md): a pybind11 extension, tripod._tripod, over the
# static libraries, and a pure-Python package around it (the station's client among it).
#
# Build tree: ${CMAKE_BINARY_DIR}/python/tripod/ holds the package, so PYTHONPATH=build/python imports
# it. Install: ${TRIPOD_PYTHON_INSTALL_DIR}/tripod (default lib/python3/dist-packages, Debian's place for
# packages of every Python 3).

# Debian's interpreter, which has numpy (a pyenv shim earlier on PATH may not)
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)

set(TRIPOD_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages" CACHE STRING
    "where cmake --install puts the Python package tripod (relative to the prefix, or absolute)")

set(TRIPOD_PY_DIR ${CMAKE_BINARY_DIR}/python/tripod)
pybind11_add_module(tripod_python MODULE NO_EXTRAS src/module.cpp)
target_link_libraries(tripod_python PRIVATE tripod_io tripod_sim)
set_target_properties(tripod_python PROPERTIES OUTPUT_NAME _tripod LIBRARY_OUTPUT_DIRECTORY ${TRIPOD_PY_DIR}
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_definitions(tripod_python PRIVATE TRIPOD_VERSION="${PROJECT_VERSION}")

# the package's Python files, copied beside the extension at build time
set(TRIPOD_PY_SOURCES __init__.py station.py _table.py)
set(_copied)
foreach(f ${TRIPOD_PY_SOURCES})
  add_custom_command(OUTPUT ${TRIPOD_PY_DIR}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/tripod/${f} ${TRIPOD_PY_DIR}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tripod/${f})
  list(APPEND _copied ${TRIPOD_PY_DIR}/${f})
endforeach()
add_custom_target(tripod_python_files ALL DEPENDS ${_copied})
add_dependencies(tripod_python tripod_python_files)

install(TARGETS tripod_python LIBRARY DESTINATION ${TRIPOD_PYTHON_INSTALL_DIR}/tripod COMPONENT python)
foreach(f ${TRIPOD_PY_SOURCES})
  install(FILES tripod/${f} DESTINATION ${TRIPOD_PYTHON_INSTALL_DIR}/tripod COMPONENT python)
endforeach()

if(TRIPOD_BUILD_TESTS)
  # (the top CMakeLists enables testing after adding this folder: without this, its tests would be lost)
  enable_testing()
  set(_py_env "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "TRIPOD_TOOL=$<TARGET_FILE:tripod>"
              "TRIPOD_SOURCE_DIR=${CMAKE_SOURCE_DIR}" "MPLBACKEND=Agg" "PYTHONDONTWRITEBYTECODE=1")
  # the module against the tool's JSON, the vectorised calls against the single ones
  add_test(NAME python_module
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests
                   --ignore=${CMAKE_CURRENT_SOURCE_DIR}/tests/test_station.py)
  set_tests_properties(python_module PROPERTIES ENVIRONMENT "${_py_env}" TIMEOUT 300 LABELS python)
  # the station's client against a tripod station on a tripod dcu-sim (processes in real time: one at a
  # time, as the other process tests)
  add_test(NAME python_station
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_station.py)
  set_tests_properties(python_station PROPERTIES ENVIRONMENT "${_py_env}" TIMEOUT 300 LABELS python RUN_SERIAL ON)
  # the Fig. 6 study: its PNG, and its numbers against tripod plan / dynamics
  add_test(NAME python_fig6
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests/example_fig6.py)
  set_tests_properties(python_fig6 PROPERTIES ENVIRONMENT "${_py_env};TRIPOD_FIG6_OUT=${CMAKE_BINARY_DIR}/python/fig6.png"
                       TIMEOUT 300 LABELS python)
  # an install into a temporary prefix imports with PYTHONPATH set to it
  add_test(NAME python_install
           COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DPREFIX=${CMAKE_BINARY_DIR}/python/install-test
                   -DPYTHON=${Python3_EXECUTABLE} -DDIR=${TRIPOD_PYTHON_INSTALL_DIR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/install_test.cmake)
  set_tests_properties(python_install PROPERTIES TIMEOUT 120 LABELS python)
endif()
