rths_test(model DEPS rths_model)
