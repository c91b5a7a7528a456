rths_test(report DEPS rths_report)
