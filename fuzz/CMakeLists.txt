# libFuzzer harnesses for the input parsers (issue 12) and their replay as ctests.
#
# fuzz/<name>_fuzz.cc defines LLVMFuzzerTestOneInput for one reader and is built in two ways:
#  - FORESIGHT_FUZZ=ON (clang; build-asan/ in scripts/test.sh, or scripts/fuzz.sh's own
#    build-fuzz/): <name>_fuzz, linked with libFuzzer; the top-level CMakeLists.txt instruments
#    every library for it (fuzzer-no-link, ASan, UBSan).
#  - FORESIGHT_BUILD_TESTS=ON (any compiler, with or without FORESIGHT_FUZZ): <name>_replay, the
#    same source with replay_main.cc, and the ctest fuzz_<name>, which runs it on corpus/<name>/
#    (the seeds) and regressions/<name>/ (every input that once crashed the harness); under ASan
#    and UBSan in build-asan/. Without libFuzzer's runtime the coverage callbacks of a FUZZ build
#    resolve to the sanitizer runtime's empty defaults.
# corpus/model_file/ holds small models written by SavePredictorModel (1 group, H = F = 2, M = 2;
# one with a root model and activity bins; one re-labelled as format version 1), not trained ones.
set(deps_archive foresight::motion)
set(deps_scenario foresight::sim)
set(deps_model_file foresight::forecast ZLIB::ZLIB)

foreach(name IN ITEMS archive scenario model_file)
  if(FORESIGHT_FUZZ)
    add_executable(${name}_fuzz ${name}_fuzz.cc)
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
    target_link_libraries(${name}_fuzz PRIVATE ${deps_${name}})
  endif()
  if(FORESIGHT_BUILD_TESTS)
    add_executable(${name}_replay ${name}_fuzz.cc replay_main.cc)
    target_link_libraries(${name}_replay PRIVATE ${deps_${name}})
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    # A harness without a crash so far has no regressions folder (git keeps no empty folders).
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME fuzz_${name} COMMAND ${name}_replay ${inputs})
    set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endforeach()
