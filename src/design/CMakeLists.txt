rths_module(design DEPS rths_stability rths_compensation)
target_link_libraries(rths_design PRIVATE fmt::fmt)
