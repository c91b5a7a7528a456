rths_module(compensation DEPS rths_symbolic rths_model)
target_link_libraries(rths_compensation PRIVATE PkgConfig::GINAC fmt::fmt)
