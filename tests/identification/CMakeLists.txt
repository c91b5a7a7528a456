rths_test(identification DEPS rths_identification rths_simulation rths_test_support)
# The .mat reader's tests write their files with matio.
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
target_link_libraries(test_identification PRIVATE PkgConfig::MATIO)
# The loop-file writer's test parses the file back with toml++.
target_link_libraries(test_identification PRIVATE PkgConfig::TOMLPP)
