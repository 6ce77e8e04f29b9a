# The simulation library (MuJoCo scene, replay, robot, controller, recording, scenarios) and the
# one command-line program.
file(GLOB FORESIGHT_SIM_SOURCES CONFIGURE_DEPENDS sim/*.cc)
add_library(foresight_sim STATIC ${FORESIGHT_SIM_SOURCES})
target_include_directories(foresight_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/sim)
# nlohmann_json is PUBLIC: run.h, prediction.h and safety_metrics.h include it.
target_link_libraries(foresight_sim PUBLIC foresight::predictor mujoco::mujoco nlohmann_json::nlohmann_json
                                    PRIVATE yaml-cpp OSMesa)
# The shipped files (share_dir.h): the source tree first, else <bin>/../share/foresight when
# installed. FORESIGHT_MODELS_DIR and FORESIGHT_SCENARIOS_DIR name the source tree's folders for
# the tests and benchmarks of this build only (not exported).
file(RELATIVE_PATH FORESIGHT_SHARE_FROM_BIN ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/foresight)
target_compile_definitions(foresight_sim
  PRIVATE FORESIGHT_SOURCE_DIR="${CMAKE_SOURCE_DIR}" FORESIGHT_SHARE_FROM_BIN="${FORESIGHT_SHARE_FROM_BIN}"
  PUBLIC "$<BUILD_INTERFACE:FORESIGHT_MODELS_DIR=\"${CMAKE_SOURCE_DIR}/models\">"
         "$<BUILD_INTERFACE:FORESIGHT_SCENARIOS_DIR=\"${CMAKE_SOURCE_DIR}/scenarios\">")
set_target_properties(foresight_sim PROPERTIES EXPORT_NAME sim UNITY_BUILD ${FORESIGHT_UNITY_BUILD})
add_library(foresight::sim ALIAS foresight_sim)
add_library(Foresight::sim ALIAS foresight_sim)

file(GLOB FORESIGHT_CLI_SOURCES CONFIGURE_DEPENDS cli/*.cc)
add_executable(foresight ${FORESIGHT_CLI_SOURCES})
target_include_directories(foresight PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(foresight PRIVATE foresight::sim foresight::predictor CLI11::CLI11
                                        nlohmann_json::nlohmann_json)
target_compile_definitions(foresight PRIVATE FORESIGHT_VERSION="${PROJECT_VERSION}")
set_target_properties(foresight PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
                                           UNITY_BUILD ${FORESIGHT_UNITY_BUILD})
