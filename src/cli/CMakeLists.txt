file(GLOB cli_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
list(REMOVE_ITEM cli_srcs "${CMAKE_CURRENT_SOURCE_DIR}/main.cpp")
# The commands as a library, so that tests can run them in-process.
add_library(rths_cli STATIC ${cli_srcs})
target_include_directories(rths_cli PUBLIC "${PROJECT_SOURCE_DIR}/src")
target_link_libraries(rths_cli PUBLIC rths_stability rths_compensation rths_design rths_simulation rths_identification rths_report
                      CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
add_executable(rths main.cpp)
target_link_libraries(rths PRIVATE rths_cli)
