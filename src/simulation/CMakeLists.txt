rths_module(simulation DEPS rths_stability rths_compensation rths_model OpenMP::OpenMP_CXX)
target_link_libraries(rths_simulation PRIVATE fmt::fmt)
