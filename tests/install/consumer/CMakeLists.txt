# A project outside Foresight using its installed CMake package (tests/install/install_test.sh
# builds it against `cmake --install build --prefix P` with -DCMAKE_PREFIX_PATH=P).
cmake_minimum_required(VERSION 3.25)
project(foresight_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Foresight 0.1 REQUIRED)

add_executable(consumer main.cc)
target_compile_options(consumer PRIVATE -Wall -Wextra)
target_link_libraries(consumer PRIVATE Foresight::predictor Foresight::sim)
# The installed default model: <prefix>/share/foresight/models/p1_6d.fsgp.
target_compile_definitions(consumer PRIVATE CONSUMER_MODEL="${Foresight_MODELS_DIR}/p1_6d.fsgp"
                                            CONSUMER_SCENARIO="${Foresight_SCENARIOS_DIR}/smoke.yaml")
