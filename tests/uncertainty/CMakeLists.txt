rths_test(uncertainty DEPS rths_uncertainty)
