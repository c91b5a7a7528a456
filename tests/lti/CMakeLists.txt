rths_test(lti DEPS rths_lti OpenMP::OpenMP_CXX)
