# The Python module `aerograsp` (pybind11): build/python/aerograsp/ holds __init__.py, the stub and
# the compiled _aerograsp, so `PYTHONPATH=build/python python3 -c "import aerograsp"` works.
# Its tests (app/python/tests, pytest) run as the ctest `python_test`.
include(GNUInstallDirs)
# NO_EXTRAS: no link-time optimisation (a 16 s serial link here for a thin wrapper).
pybind11_add_module(_aerograsp NO_EXTRAS aerograsp_module.cc)
target_link_libraries(_aerograsp PRIVATE aerograsp_io aerograsp_runtime aerograsp_modeling
  aerograsp_grasp)
target_include_directories(_aerograsp PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(_aerograsp PRIVATE ${AEROGRASP_WARNINGS})

set(AEROGRASP_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/aerograsp)
set_target_properties(_aerograsp PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${AEROGRASP_PYTHON_DIR})
set(_py_files __init__.py __init__.pyi py.typed)
foreach(f ${_py_files})
  configure_file(aerograsp/${f} ${AEROGRASP_PYTHON_DIR}/${f} COPYONLY)
endforeach()

# Installed into its own component: the module links the modeling pipeline (Ceres), which the
# drone-side `runtime` component leaves out on purpose.
set(AEROGRASP_PYTHON_INSTALL_DIR
  "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
  CACHE STRING "Where `cmake --install` puts the aerograsp Python package (relative to the prefix)")
install(TARGETS _aerograsp LIBRARY DESTINATION ${AEROGRASP_PYTHON_INSTALL_DIR}/aerograsp
  COMPONENT python)
foreach(f ${_py_files})
  install(FILES aerograsp/${f} DESTINATION ${AEROGRASP_PYTHON_INSTALL_DIR}/aerograsp
    COMPONENT python)
endforeach()

if(AEROGRASP_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, pytest"
    RESULT_VARIABLE _py_test_modules OUTPUT_QUIET ERROR_QUIET)
  set(_py_env "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${PROJECT_BINARY_DIR}/python;AEROGRASP_BIN=${PROJECT_BINARY_DIR}/bin/aerograsp")
  if(_py_test_modules EQUAL 0)
    add_test(NAME python_test
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider app/python/tests
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  else()
    message(STATUS "python_test will be skipped: ${Python3_EXECUTABLE} lacks numpy or pytest")
    add_test(NAME python_test
      COMMAND ${Python3_EXECUTABLE} -c
        "import sys; print('python_test skipped: ${Python3_EXECUTABLE} lacks numpy or pytest (apt-get install python3-numpy python3-pytest)'); sys.exit(77)")
    set_tests_properties(python_test PROPERTIES SKIP_RETURN_CODE 77)
  endif()
  set_tests_properties(python_test PROPERTIES TIMEOUT 600 COST 40 ENVIRONMENT "${_py_env}")
endif()
