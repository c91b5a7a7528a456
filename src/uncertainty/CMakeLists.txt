rths_module(uncertainty DEPS rths_model)
