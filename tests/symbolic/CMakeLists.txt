rths_test(symbolic DEPS rths_symbolic rths_model)
