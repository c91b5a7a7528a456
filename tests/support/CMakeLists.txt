# Independent references the tests compare the library with: implementations of the same quantity
# by another route, which the library itself does not use.
add_library(rths_test_support STATIC eq1_virtual_rths.cpp eq1_sampled_data.cpp)
target_include_directories(rths_test_support PUBLIC "${PROJECT_SOURCE_DIR}/tests")
target_link_libraries(rths_test_support PUBLIC rths_simulation rths_stability PRIVATE fmt::fmt)
