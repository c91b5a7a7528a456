# libFuzzer targets (clang only): configure with -DCMAKE_CXX_COMPILER=clang++ -DRTHS_FUZZ=ON.
# Each tests/fuzz/fuzz_<name>.cpp becomes fuzz_<name>; its seed corpus is tests/fuzz/corpus/<name>/.
file(GLOB fuzz_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")
foreach(src ${fuzz_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE rths_cli)
endforeach()
