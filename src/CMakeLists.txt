# The simulation library (MuJoCo scene, replay, robot, controller, recording, scenarios) and the
# one command-line program.
file(GLOB FORESIGHT_SIM_SOURCES CONFIGURE_DEPENDS sim/*.cc)
add_library(foresight_sim STATIC ${FORESIGHT_SIM_SOURCES})
target_include_directories(foresight_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/sim)
target_link_libraries(foresight_sim PUBLIC foresight::predictor mujoco::mujoco
                                    PRIVATE yaml-cpp OSMesa nlohmann_json::nlohmann_json)
target_compile_definitions(foresight_sim PUBLIC
  FORESIGHT_MODELS_DIR="${CMAKE_SOURCE_DIR}/models"
  FORESIGHT_SCENARIOS_DIR="${CMAKE_SOURCE_DIR}/scenarios")
add_library(foresight::sim ALIAS foresight_sim)

file(GLOB FORESIGHT_CLI_SOURCES CONFIGURE_DEPENDS cli/*.cc)
add_executable(foresight ${FORESIGHT_CLI_SOURCES})
target_include_directories(foresight PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(foresight PRIVATE foresight::sim foresight::predictor CLI11::CLI11
                                        nlohmann_json::nlohmann_json)
set_target_properties(foresight PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
