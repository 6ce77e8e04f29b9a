# Google Benchmark programs: one executable per bench/*_bench.cc, linked with everything.
# Run e.g. build/bench/motion_io_bench --benchmark_min_time=1; numbers go to the README.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(source ${bench_sources})
  get_filename_component(stem ${source} NAME_WE)
  add_executable(${stem} ${source})
  # Only the simulation benchmark needs the simulation library (and its long build).
  if(stem MATCHES "^sim")
    target_link_libraries(${stem} PRIVATE foresight::sim)
  endif()
  target_link_libraries(${stem} PRIVATE foresight::predictor benchmark::benchmark_main)
  target_compile_definitions(${stem} PRIVATE FORESIGHT_BENCH_SHARED_DIR="${FORESIGHT_SHARED_DIR}")
endforeach()
