rths_test(reproduction DEPS rths_cli)
