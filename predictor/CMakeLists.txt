# The predictor library: no MuJoCo, no YAML. Three components so that each can be built and
# tested on its own; foresight::predictor is all of them.
#   motion  : archive reading, skeleton, rotations, forward kinematics, datasets and windows
#   metrics : the evaluation metrics (KDE NLL, CRPS, coverage, MAE, ADE/FDE/APD)
#   gp      : the batched sparse-variational LMC GP and its training
#   forecast: model files, forecasts, samples and occupancy (positions) from a trained model
#   eval    : the evaluation protocols P1 and P2 with baselines (forecast + metrics)

# foresight_component(<name> <public deps...>): a static library from src/<name>/*.cc.
function(foresight_component name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${name}/*.cc)
  if(NOT sources)
    # Nothing written yet: an empty library keeps every link line valid.
    set(sources ${CMAKE_CURRENT_BINARY_DIR}/empty_${name}.cc)
    file(WRITE ${sources} "// empty component ${name}\n")
  endif()
  add_library(foresight_${name} STATIC ${sources})
  target_include_directories(foresight_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                               PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(foresight_${name} PUBLIC Eigen3::Eigen ${ARGN})
  # Installed and exported as Foresight::<name> (cmake/ForesightInstall.cmake).
  set_target_properties(foresight_${name} PROPERTIES EXPORT_NAME ${name}
                                                     UNITY_BUILD ${FORESIGHT_UNITY_BUILD})
  add_library(foresight::${name} ALIAS foresight_${name})
  add_library(Foresight::${name} ALIAS foresight_${name})
endfunction()

foresight_component(motion)
target_link_libraries(foresight_motion PRIVATE ZLIB::ZLIB)
target_compile_definitions(foresight_motion PRIVATE
  FORESIGHT_DEFAULT_DATA_DIR="${FORESIGHT_SHARED_DIR}/data/h3.6m")
foresight_component(metrics foresight_motion OpenMP::OpenMP_CXX)
foresight_component(gp foresight_motion OpenMP::OpenMP_CXX)
target_link_libraries(foresight_gp PRIVATE ZLIB::ZLIB)
foresight_component(forecast foresight_gp foresight_motion)
# nlohmann_json is PUBLIC: model_info.h returns a JSON object.
target_link_libraries(foresight_forecast PRIVATE ZLIB::ZLIB PUBLIC nlohmann_json::nlohmann_json)
foresight_component(eval foresight_forecast foresight_metrics OpenMP::OpenMP_CXX)

add_library(foresight_predictor INTERFACE)
target_link_libraries(foresight_predictor INTERFACE foresight_motion foresight_gp foresight_forecast foresight_eval
                                                        foresight_metrics)
set_target_properties(foresight_predictor PROPERTIES EXPORT_NAME predictor)
add_library(foresight::predictor ALIAS foresight_predictor)
add_library(Foresight::predictor ALIAS foresight_predictor)

# -march=x86-64-v3 is global here (top-level CMakeLists.txt): code compiled against the installed
# headers must use it too, or Eigen's alignment (and so the ABI of fixed-size types) differs.
if(FORESIGHT_HOST_HAS_AVX2)
  target_compile_options(foresight_motion INTERFACE $<INSTALL_INTERFACE:-march=x86-64-v3>)
endif()
