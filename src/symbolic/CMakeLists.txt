rths_module(symbolic DEPS rths_lti)
target_link_libraries(rths_symbolic PRIVATE PkgConfig::GINAC)
