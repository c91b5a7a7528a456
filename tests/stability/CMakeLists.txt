rths_test(stability DEPS rths_stability)
