rths_module(stability DEPS rths_uncertainty rths_model OpenMP::OpenMP_CXX)
