rths_module(identification DEPS rths_stability rths_model)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
target_link_libraries(rths_identification PRIVATE PkgConfig::FFTW PkgConfig::MATIO)
