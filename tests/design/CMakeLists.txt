rths_test(design DEPS rths_design fmt::fmt)
