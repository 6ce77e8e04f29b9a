# libFuzzer harnesses for the input parsers (issue 12) and their replay as ctests.
#
# fuzz/<name>_fuzz.cc defines LLVMFuzzerTestOneInput for one reader and is built in one of two ways:
#  - FORESIGHT_FUZZ=ON (clang, build-fuzz/, scripts/fuzz.sh): <name>_fuzz, linked with libFuzzer;
#    the top-level CMakeLists.txt instruments every library for it (fuzzer-no-link, ASan, UBSan).
#  - otherwise (the GCC builds): <name>_replay, the same source with replay_main.cc, and the ctest
#    fuzz_<name>, which runs it on corpus/<name>/ (the seeds) and regressions/<name>/ (every input
#    that once crashed the harness); under ASan and UBSan in build-asan/.
# corpus/model_file/ holds small models written by SavePredictorModel (1 group, H = F = 2, M = 2;
# one with a root model and activity bins; one re-labelled as format version 1), not trained ones.
set(deps_archive foresight::motion)
set(deps_scenario foresight::sim)
set(deps_model_file foresight::forecast ZLIB::ZLIB)

foreach(name IN ITEMS archive scenario model_file)
  if(FORESIGHT_FUZZ)
    set(target ${name}_fuzz)
    add_executable(${target} ${name}_fuzz.cc)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    set(target ${name}_replay)
    add_executable(${target} ${name}_fuzz.cc replay_main.cc)
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    # A harness without a crash so far has no regressions folder (git keeps no empty folders).
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME fuzz_${name} COMMAND ${target} ${inputs})
    set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
  target_link_libraries(${target} PRIVATE ${deps_${name}})
endforeach()
