cmake_minimum_required(VERSION 3.25)
project(rths VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(RTHS_BUILD_TESTS "Build the Catch2 test suite" ON)
option(RTHS_BUILD_BENCH "Build the benchmarks" ON)

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(OpenMP REQUIRED)
pkg_check_modules(GINAC REQUIRED IMPORTED_TARGET ginac)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
pkg_check_modules(FFTW REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Boost REQUIRED COMPONENTS iostreams)

# Where the shared data (paper, ground motions) lives relative to a checkout: ../shared.
set(RTHS_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared folder beside the checkout")

add_compile_options(-Wall -Wextra -Wpedantic)

# RTHS_SANITIZE=ON builds everything with AddressSanitizer and UndefinedBehaviorSanitizer (the
# sanitizer stage of CI, scripts/run-sanitizers).
option(RTHS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(RTHS_SANITIZE)
  # -g1: line tables and function names, which is what a sanitizer's report shows; the full
  # debug information made each executable about 500 MB, and reading it to symbolize the
  # suppressed leaks of CLN's static tables cost every process 0.2 s at exit.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1 -g1)
  # -no-pie: a position-dependent executable needs no start-up relocation, which took half of
  # each process' 0.3 s start (the suite starts some two thousand: one per test case, and the
  # command-line tests' runs of rths).
  add_link_options(-fsanitize=address,undefined -no-pie)
  # Tests that scale their size to the build (the sanitizers make every call about ten times slower).
  add_compile_definitions(RTHS_SANITIZED=1)
endif()

# RTHS_FUZZ=ON (with clang++) instruments everything for libFuzzer and builds tests/fuzz.
option(RTHS_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang++)" OFF)
if(RTHS_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# The Python module `rths` (src/python), built into build/python when pybind11 and the Python
# headers are found (RTHS_BUILD_PYTHON). Debian's interpreter is the default: scripts/install-deps
# installs numpy, pytest and matplotlib for it (-DPython3_EXECUTABLE=... chooses another). Not in
# the sanitizer and fuzzing builds, whose runtimes a Python interpreter does not load.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python interpreter of the module and its tests")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(Python3_FOUND AND pybind11_FOUND AND NOT RTHS_SANITIZE AND NOT RTHS_FUZZ)
  set(rths_python_default ON)
else()
  set(rths_python_default OFF)
endif()
option(RTHS_BUILD_PYTHON "Build the Python module rths into build/python (pybind11-dev, python3-dev)" ${rths_python_default})
message(STATUS "Python module rths (RTHS_BUILD_PYTHON): ${RTHS_BUILD_PYTHON}")
if(RTHS_BUILD_PYTHON)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "RTHS_BUILD_PYTHON needs pybind11 (Debian: pybind11-dev) and the Python headers (python3-dev)")
  endif()
  # The module is a shared object: the libraries it links are compiled position-independent.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# One library target per module, dependencies one way only (STYLE.md).
function(rths_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
  add_library(rths_${name} STATIC ${srcs})
  target_include_directories(rths_${name} PUBLIC "${PROJECT_SOURCE_DIR}/src")
  target_link_libraries(rths_${name} PUBLIC ${M_DEPS})
endfunction()

foreach(module lti symbolic model compensation uncertainty stability design simulation identification report cli)
  add_subdirectory(src/${module})
endforeach()

if(RTHS_BUILD_PYTHON)
  add_subdirectory(src/python)
endif()

if(RTHS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RTHS_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(RTHS_BUILD_BENCH AND EXISTS "${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt")
  add_subdirectory(bench)
endif()
