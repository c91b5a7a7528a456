rths_module(identification DEPS rths_stability rths_model)
target_link_libraries(rths_identification PRIVATE PkgConfig::FFTW)
