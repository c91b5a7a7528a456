rths_test(simulation DEPS rths_simulation)
