# The `foresight` Python module (foresight_module.cc, pybind11): the forecaster, the archive
# reader and the scenario runs with NumPy arrays. FORESIGHT_BUILD_PYTHON: AUTO (the default)
# builds it when pybind11 and the Python 3 development files are found, looking again at every
# configure (a build folder configured before the packages were installed picks them up), but
# not in the sanitizer and fuzzing builds, whose static libraries would need the sanitizer
# runtimes preloaded into python; ON requires it, OFF leaves it out.
#
#   <build>/python/foresight.cpython-*.so   import with PYTHONPATH=<build>/python
#   P/${FORESIGHT_PYTHON_INSTALL_DIR}/       after cmake --install <build> --prefix P

set(FORESIGHT_BUILD_PYTHON AUTO CACHE STRING "Build the foresight Python module: AUTO, ON or OFF")
set_property(CACHE FORESIGHT_BUILD_PYTHON PROPERTY STRINGS AUTO ON OFF)
if(FORESIGHT_BUILD_PYTHON STREQUAL "AUTO" AND (FORESIGHT_SANITIZE OR FORESIGHT_FUZZ))
  message(STATUS "foresight Python module: off in the sanitizer and fuzzing builds")
  return()
elseif(NOT FORESIGHT_BUILD_PYTHON STREQUAL "AUTO" AND NOT FORESIGHT_BUILD_PYTHON)
  return()
endif()

# Debian's interpreter by default: a pyenv `python3` first on PATH may lack numpy, and the
# module must be built for the Python that imports it.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
endif()
find_package(Python3 3.8 QUIET COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT pybind11_FOUND)
  if(FORESIGHT_BUILD_PYTHON STREQUAL "AUTO")
    message(STATUS "foresight Python module: off (needs pybind11-dev and python3-dev)")
    return()
  endif()
  message(FATAL_ERROR "FORESIGHT_BUILD_PYTHON is ON but pybind11 or the Python 3 development "
                      "files were not found (apt install pybind11-dev python3-dev)")
endif()
# For the tests (tests/python/python_tests.cmake, the install test) in other directories.
set(FORESIGHT_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "")
message(STATUS "foresight Python module: on (Python ${Python3_VERSION} at ${Python3_EXECUTABLE}, "
               "pybind11 ${pybind11_VERSION})")

# Debian's python3 looks in <prefix>/lib/python3/dist-packages (no multiarch part, unlike
# CMAKE_INSTALL_LIBDIR under /usr).
set(FORESIGHT_PYTHON_INSTALL_DIR "lib/python3/dist-packages"
    CACHE STRING "Where cmake --install puts the Python module, relative to the prefix")
# The installed module finds the installed models, scripts and scenarios from its own place
# (sim/share_dir.h), as the installed program does from bin/.
file(RELATIVE_PATH FORESIGHT_SHARE_FROM_MODULE
     ${CMAKE_INSTALL_PREFIX}/${FORESIGHT_PYTHON_INSTALL_DIR} ${CMAKE_INSTALL_FULL_DATADIR}/foresight)

# NO_EXTRAS: no link-time optimisation or stripping; the module only converts, every number
# comes from the same static libraries as the program's.
pybind11_add_module(foresight_python MODULE NO_EXTRAS foresight_module.cc)
target_link_libraries(foresight_python PRIVATE foresight::sim foresight::predictor
                                               nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
target_compile_definitions(foresight_python PRIVATE
  FORESIGHT_VERSION="${PROJECT_VERSION}" FORESIGHT_SHARE_FROM_MODULE="${FORESIGHT_SHARE_FROM_MODULE}")
set_target_properties(foresight_python PROPERTIES OUTPUT_NAME foresight
                                                  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
install(TARGETS foresight_python LIBRARY DESTINATION ${FORESIGHT_PYTHON_INSTALL_DIR})
