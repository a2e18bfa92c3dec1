# ctest python_install: `cmake --install` of the Python component into a temporary prefix, then
# `import tripod` from there alone (PYTHONPATH the installed folder, run outside the build tree).
# -DBUILD=build dir -DPREFIX=temporary prefix -DPYTHON=interpreter -DDIR=TRIPOD_PYTHON_INSTALL_DIR
file(REMOVE_RECURSE ${PREFIX})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${PREFIX} --component python
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed (${rc}):\n${out}\n${err}")
endif()
if(IS_ABSOLUTE ${DIR})
  set(site ${DIR})
else()
  set(site ${PREFIX}/${DIR})
endif()
if(NOT EXISTS ${site}/tripod/__init__.py)
  message(FATAL_ERROR "no ${site}/tripod/__init__.py after the install:\n${out}")
endif()
set(probe "import sys, tripod, numpy as np\n\
assert tripod.__file__.startswith(sys.argv[1]), tripod.__file__\n\
r = tripod.Robot()\n\
l = r.ik(np.array([[-0.297, 1.117, 0.7595, 0.323]]))\n\
q = r.fk(l)\n\
assert abs(q[0, 0] + 0.297) < 1e-9, q\n\
print('installed tripod', tripod.__version__, 'at', tripod.__file__)\n")
execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${site} PYTHONDONTWRITEBYTECODE=1
                        ${PYTHON} -c "${probe}" ${site}
                WORKING_DIRECTORY ${PREFIX} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "import from the installed prefix failed (${rc})")
endif()
file(REMOVE_RECURSE ${PREFIX})
