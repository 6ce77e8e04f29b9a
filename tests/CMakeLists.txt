include(GoogleTest)

# Shared test helpers (paths to ../shared, matrix comparison, JSON fixtures).
add_library(foresight_test_util STATIC common/test_util.cc)
target_include_directories(foresight_test_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(foresight_test_util PUBLIC Eigen3::Eigen GTest::gtest nlohmann_json::nlohmann_json)
target_compile_definitions(foresight_test_util PRIVATE
  FORESIGHT_TEST_SHARED_DIR="${FORESIGHT_SHARED_DIR}"
  FORESIGHT_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FORESIGHT_TEST_BINARY_DIR="${CMAKE_BINARY_DIR}")

# A random-parameter predictor model shared by the forecast and evaluation tests.
add_library(foresight_test_models STATIC common/random_model.cc)
target_link_libraries(foresight_test_models PUBLIC foresight::forecast foresight_test_util)

# foresight_add_tests(<folder> <library>): one executable per <folder>/*_test.cc, named
# <folder with / replaced by _>_<stem>, linked with <library>; every TEST becomes a ctest.
function(foresight_add_tests folder library)
  file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  string(REPLACE "/" "_" prefix ${folder})
  foreach(source IN LISTS test_sources)
    get_filename_component(stem ${source} NAME_WE)
    set(target ${prefix}_${stem})
    add_executable(${target} ${source})
    target_link_libraries(${target} PRIVATE ${library} foresight_test_util GTest::gtest_main GTest::gmock)
    gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "FORESIGHT_BINARY_DIR=${CMAKE_BINARY_DIR}")
  endforeach()
endfunction()

foresight_add_tests(predictor/motion foresight::motion)
foresight_add_tests(predictor/metrics foresight::metrics)
foresight_add_tests(predictor/gp foresight::gp)
foresight_add_tests(predictor/forecast foresight_test_models)
foresight_add_tests(predictor/eval "foresight::eval;foresight_test_models")
foresight_add_tests(sim foresight::sim)
foresight_add_tests(cli foresight::sim)

# CLI end-to-end tests drive the real executable.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_tests.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_tests.cmake)
endif()

# The model-file test re-seals corrupted files with zlib's CRC-32.
if(TARGET predictor_forecast_forecast_test)
  target_link_libraries(predictor_forecast_forecast_test PRIVATE ZLIB::ZLIB)
endif()

# The Python module (python/): pytest with the module's interpreter (tests/python/).
set(_foresight_install_python "")
if(TARGET foresight_python)
  include(${CMAKE_CURRENT_SOURCE_DIR}/python/python_tests.cmake)
  set(_foresight_install_python ${FORESIGHT_PYTHON_EXECUTABLE} ${FORESIGHT_PYTHON_INSTALL_DIR})
endif()

# The CMake package: installs this build into a scratch prefix, builds and runs the consumer
# project (tests/install/consumer) against it, and runs the installed program from elsewhere
# (and imports the installed Python module, when it is built).
# no_sanitizer: the installed static libraries of an ASan build need -fsanitize=... on the
# consumer's link line, which the package does not carry; the sanitizer build checks nothing
# here that the cli tests do not.
add_test(NAME install_package
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR} ${FORESIGHT_SHARED_DIR}/data/h3.6m
                 ${CMAKE_BINARY_DIR}/test_scratch/install ${CMAKE_COMMAND} ${CMAKE_CXX_COMPILER}
                 ${_foresight_install_python})
set_tests_properties(install_package PROPERTIES LABELS "install;no_sanitizer" TIMEOUT 300)

# The Slurm route of `foresight sweep`: a one-node cluster on localhost, a 4-run array submitted
# with sbatch and collected (tests/slurm/slurm_test.sh; skipped with a message, exit 77, where the
# daemons cannot start). no_sanitizer: it checks the job list and the scheduler, not our memory.
add_test(NAME slurm_sweep
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh ${CMAKE_BINARY_DIR}/foresight
                 ${CMAKE_SOURCE_DIR} ${FORESIGHT_SHARED_DIR}/data/h3.6m
                 ${CMAKE_BINARY_DIR}/test_scratch/slurm)
set_tests_properties(slurm_sweep PROPERTIES LABELS "slurm;no_sanitizer" TIMEOUT 300
                                            SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# The GNU parallel route: the same emitted job list run by `parallel -j 2` and collected
# (tests/parallel/parallel_test.sh; skipped, exit 77, without parallel).
add_test(NAME parallel_sweep
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/parallel/parallel_test.sh
                 ${CMAKE_BINARY_DIR}/foresight ${CMAKE_SOURCE_DIR}
                 ${FORESIGHT_SHARED_DIR}/data/h3.6m ${CMAKE_BINARY_DIR}/test_scratch/parallel)
set_tests_properties(parallel_sweep PROPERTIES LABELS "parallel;no_sanitizer" TIMEOUT 300
                                               SKIP_RETURN_CODE 77)
