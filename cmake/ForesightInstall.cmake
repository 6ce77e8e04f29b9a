# What `cmake --install <build> --prefix P` puts where (included from the top-level CMakeLists.txt):
#   P/bin/foresight
#   P/lib/libforesight_{motion,metrics,gp,forecast,eval,sim}.a
#   P/include/foresight/{predictor,sim}/*.h
#   P/share/foresight/{models,scripts,scenarios}/  the trained models (*.fsgp), the plot scripts
#       the program runs and the shipped scenarios (with scenarios/eval/); the installed program
#       finds them there (sim/share_dir.h). The MJCF files of models/ are not installed: the
#       simulation generates its scene in memory and reads none.
#   P/lib/cmake/Foresight/  ForesightConfig.cmake, ForesightConfigVersion.cmake and the exported
#       targets Foresight::predictor (with Foresight::motion, ::metrics, ::gp, ::forecast, ::eval)
#       and Foresight::sim.
include(CMakePackageConfigHelpers)

set(FORESIGHT_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/Foresight)
set(FORESIGHT_INSTALL_SHAREDIR ${CMAKE_INSTALL_DATADIR}/foresight)

install(TARGETS foresight RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS foresight_motion foresight_metrics foresight_gp foresight_forecast foresight_eval
                foresight_predictor foresight_sim
        EXPORT ForesightTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/predictor/include/ ${PROJECT_SOURCE_DIR}/src/include/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")

file(GLOB _foresight_models CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/models/*.fsgp)
file(GLOB _foresight_scripts CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scripts/*.py)
install(FILES ${_foresight_models} DESTINATION ${FORESIGHT_INSTALL_SHAREDIR}/models)
install(FILES ${_foresight_scripts} DESTINATION ${FORESIGHT_INSTALL_SHAREDIR}/scripts)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios/ DESTINATION ${FORESIGHT_INSTALL_SHAREDIR}/scenarios
        FILES_MATCHING PATTERN "*.yaml")

install(EXPORT ForesightTargets NAMESPACE Foresight:: FILE ForesightTargets.cmake
        DESTINATION ${FORESIGHT_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/ForesightConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/ForesightConfig.cmake
                              INSTALL_DESTINATION ${FORESIGHT_INSTALL_CMAKEDIR}
                              PATH_VARS FORESIGHT_INSTALL_SHAREDIR)
# 0.x: a minor version may break the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/ForesightConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/ForesightConfig.cmake
              ${PROJECT_BINARY_DIR}/ForesightConfigVersion.cmake
        DESTINATION ${FORESIGHT_INSTALL_CMAKEDIR})
