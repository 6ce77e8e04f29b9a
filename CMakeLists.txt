cmake_minimum_required(VERSION 3.25)
project(foresight VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FORESIGHT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FORESIGHT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FORESIGHT_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# Unity builds of the libraries and the program (batches of 8 sources): Eigen, MuJoCo and
# nlohmann-json headers are parsed once per batch instead of once per file, which halves their
# build, the larger part of CI's two builds. Off for quicker rebuilds of a single edited file.
option(FORESIGHT_UNITY_BUILD "Build the libraries and the program as unity builds" ON)

# ccache, when installed, for every compile: CI's trees are rebuilt from scratch in every clone.
# The scripts export CCACHE_BASEDIR (the source folder) and CCACHE_NOHASHDIR, so that a clone at
# another path hits the same cache entries (paths under the base are hashed relative, and the
# -g1 builds' working folder is not hashed). A launcher given on the command line wins.
option(FORESIGHT_CCACHE "Compile through ccache when it is installed" ON)
if(FORESIGHT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(FORESIGHT_CCACHE_PROGRAM ccache)
  if(FORESIGHT_CCACHE_PROGRAM)
    set(CMAKE_C_COMPILER_LAUNCHER ${FORESIGHT_CCACHE_PROGRAM})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${FORESIGHT_CCACHE_PROGRAM})
  endif()
endif()

add_compile_options(-Wall -Wextra)
# Position-independent code, so that the static libraries link into shared objects (the Python
# module in python/, a consumer's plugin). Without semantic interposition, which nothing here
# relies on, the compiler still inlines and optimises across functions as in the default PIE code.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
add_compile_options(-fno-semantic-interposition)

# AVX2 + FMA roughly halve GP training time. Enabled only when this machine runs such code (the
# build machine is the machine that runs it, as in CI); it must be global, never per target,
# because Eigen's alignment and ABI must agree across all translation units.
option(FORESIGHT_ENABLE_AVX2 "Compile for x86-64-v3 (AVX2, FMA) when the build machine supports it" ON)
if(FORESIGHT_ENABLE_AVX2)
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS "-march=x86-64-v3")
  check_cxx_source_runs("
    #include <immintrin.h>
    int main() {
      __m256d a = _mm256_set1_pd(1.5), b = _mm256_set1_pd(2.0);
      __m256d c = _mm256_fmadd_pd(a, b, a);
      double out[4]; _mm256_storeu_pd(out, c);
      return out[0] == 4.5 && __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1;
    }" FORESIGHT_HOST_HAS_AVX2)
  unset(CMAKE_REQUIRED_FLAGS)
  if(FORESIGHT_HOST_HAS_AVX2)
    add_compile_options(-march=x86-64-v3)
  endif()
endif()
if(FORESIGHT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# The libFuzzer harnesses (fuzz/, scripts/fuzz.sh; clang only): coverage instrumentation and the
# sanitizers in every library, each harness adds libFuzzer's main; -O1 -g1 keeps builds short
# (and at -O1 clang cannot vectorise the `omp simd` loops, which it would warn about).
option(FORESIGHT_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang; scripts/fuzz.sh)" OFF)
if(FORESIGHT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -O1 -g1 -Wno-pass-failed
                      "SHELL:-include ${CMAKE_SOURCE_DIR}/fuzz/source_location_compat.h")
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(mujoco REQUIRED)
find_package(yaml-cpp REQUIRED)

# Where tests and defaults find the shared data and fixtures (../shared beside the checkout).
set(FORESIGHT_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder (data, fixtures)")

include(GNUInstallDirs)
add_subdirectory(predictor)
add_subdirectory(src)
# The `foresight` Python module (pybind11), when pybind11 and Python 3 are found.
add_subdirectory(python)
# cmake --install build --prefix P: the program, libraries, headers, shipped files and the CMake
# package (find_package(Foresight) -> Foresight::predictor, Foresight::sim).
include(cmake/ForesightInstall.cmake)

if(FORESIGHT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FORESIGHT_BUILD_TESTS OR FORESIGHT_FUZZ)
  add_subdirectory(fuzz)  # the harnesses (FORESIGHT_FUZZ), else their replay as ctests
endif()
if(FORESIGHT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
