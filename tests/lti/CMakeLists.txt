rths_test(lti DEPS rths_lti)
