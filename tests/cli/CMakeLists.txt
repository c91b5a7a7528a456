rths_test(cli DEPS rths_cli)
if(TARGET test_cli)
  add_dependencies(test_cli rths)
endif()
