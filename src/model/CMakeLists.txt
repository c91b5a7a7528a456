rths_module(model DEPS rths_lti rths_symbolic)
target_link_libraries(rths_model PRIVATE PkgConfig::TOMLPP fmt::fmt)
