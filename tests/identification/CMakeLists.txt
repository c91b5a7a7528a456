if(TARGET rths_simulation)
  rths_test(identification DEPS rths_identification rths_simulation)
  target_compile_definitions(test_identification PRIVATE RTHS_HAVE_SIMULATION=1)
else()
  rths_test(identification DEPS rths_identification)
endif()
# The .mat reader's tests write their files with matio.
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
target_link_libraries(test_identification PRIVATE PkgConfig::MATIO)
# The loop-file writer's test parses the file back with toml++.
target_link_libraries(test_identification PRIVATE PkgConfig::TOMLPP)
