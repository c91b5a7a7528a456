find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 main shared by every test executable, compiled once.
add_library(rths_catch_main STATIC catch_main.cpp)
target_link_libraries(rths_catch_main PUBLIC Catch2::Catch2)
target_compile_definitions(rths_catch_main PUBLIC
  RTHS_SHARED_DIR="${RTHS_SHARED_DIR}"
  RTHS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RTHS_BINARY_DIR="${PROJECT_BINARY_DIR}")

# rths_test(<module> DEPS ...), called from tests/<module>/CMakeLists.txt, builds that folder's
# *_test.cpp files into one executable.
function(rths_test module)
  cmake_parse_arguments(T "" "" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
  if(srcs)
    add_executable(test_${module} ${srcs})
    target_link_libraries(test_${module} PRIVATE rths_catch_main ${T_DEPS})
    # -w NoTests: a test name that matches nothing (a comma or semicolon in it) fails instead of passing.
    # TIMEOUT: the one timeout of every run (ctest's --timeout applies only where a test has none).
    catch_discover_tests(test_${module} TEST_PREFIX "${module}: " EXTRA_ARGS -w NoTests PROPERTIES TIMEOUT 900)
  endif()
endfunction()

add_subdirectory(support)
foreach(module lti symbolic model compensation uncertainty stability design simulation identification report cli reproduction)
  add_subdirectory(${module})
endforeach()

# The Python module's tests (tests/python, pytest), one ctest test per file so that ctest runs them
# in parallel; they import the module from build/python and run the built `rths` to compare.
if(RTHS_BUILD_PYTHON)
  file(GLOB python_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py")
  foreach(test ${python_tests})
    get_filename_component(name ${test} NAME_WE)
    add_test(NAME "python: ${name}"
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test}
             WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/python")
    set_tests_properties("python: ${name}" PROPERTIES TIMEOUT 900 ENVIRONMENT
      "PYTHONPATH=${PROJECT_BINARY_DIR}/python;RTHS_EXE=$<TARGET_FILE:rths>;RTHS_SOURCE_DIR=${PROJECT_SOURCE_DIR};RTHS_BINARY_DIR=${PROJECT_BINARY_DIR};RTHS_SHARED_DIR=${RTHS_SHARED_DIR};RTHS_CMAKE=${CMAKE_COMMAND};MPLBACKEND=Agg;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()
