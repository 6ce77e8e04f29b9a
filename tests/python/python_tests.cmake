# The Python module's tests (included from tests/CMakeLists.txt when the module is built): one
# ctest, python_bindings, runs tests/python/test_*.py with pytest under the interpreter the
# module was built for, importing the module from <build>/python. no_sanitizer: the module is not
# built in the sanitizer build (python/CMakeLists.txt).

# The C++ API's own numbers for one window, as raw doubles (forecast_dump.cc).
add_executable(python_forecast_dump ${CMAKE_CURRENT_LIST_DIR}/forecast_dump.cc)
target_link_libraries(python_forecast_dump PRIVATE foresight::predictor nlohmann_json::nlohmann_json)

add_test(NAME python_bindings
         COMMAND ${FORESIGHT_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                 --basetemp=${CMAKE_BINARY_DIR}/test_scratch/python ${CMAKE_CURRENT_LIST_DIR})
set_tests_properties(python_bindings PROPERTIES
  LABELS "python;no_sanitizer" TIMEOUT 300
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;FORESIGHT_PROGRAM=${CMAKE_BINARY_DIR}/foresight;FORESIGHT_FORECAST_DUMP=$<TARGET_FILE:python_forecast_dump>;FORESIGHT_SOURCE_DIR=${CMAKE_SOURCE_DIR};FORESIGHT_DEFAULT_DATA_ROOT=${FORESIGHT_SHARED_DIR}/data/h3.6m")
