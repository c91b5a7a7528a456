rths_module(model DEPS rths_lti rths_symbolic)
