rths_module(uncertainty DEPS rths_model)
# Ipopt stays behind weight_fit.cpp.
target_link_libraries(rths_uncertainty PRIVATE PkgConfig::IPOPT)
