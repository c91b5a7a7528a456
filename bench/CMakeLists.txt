# Each bench/<name>_bench.cpp becomes the executable bench_<name>. Benchmarks print their own
# figures and the baseline measured in the same run; they are not tests.
file(GLOB bench_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp")
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_bench$" "" name ${name})
  add_executable(bench_${name} ${src})
  target_link_libraries(bench_${name} PRIVATE rths_cli)
  target_compile_definitions(bench_${name} PRIVATE RTHS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RTHS_SHARED_DIR="${RTHS_SHARED_DIR}")
endforeach()
