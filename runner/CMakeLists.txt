# The command line, YAML case and study files, the parameter-study runner.

# Build information for `cyclo --version` and job provenance, regenerated at every build
# (the file is rewritten only when the commit or dirty state changed, so nothing rebuilds).
add_custom_target(cyclo_version_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/build_info_git.h -P ${CMAKE_CURRENT_SOURCE_DIR}/git_info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/build_info_git.h
  COMMENT "" VERBATIM)
configure_file(build_info.h.in ${CMAKE_CURRENT_BINARY_DIR}/build_info_static.h @ONLY)

file(GLOB CYCLO_RUNNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM CYCLO_RUNNER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(cyclo_runner STATIC ${CYCLO_RUNNER_SOURCES})
add_dependencies(cyclo_runner cyclo_version_info)
target_include_directories(cyclo_runner PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(cyclo_runner PUBLIC cyclo_engine cyclo_db yaml-cpp spdlog::spdlog CLI11::CLI11
                      OpenMP::OpenMP_CXX)
# The libraries' headers parsed once for all files (CLI11 alone took 5 s per file): the
# runner's compile time fell from 236 to 61 CPU seconds.
target_precompile_headers(cyclo_runner PRIVATE <CLI/CLI.hpp> <fmt/format.h> <spdlog/spdlog.h>
                          <filesystem> <map> <string> <vector>)

add_executable(cyclo main.cpp)
target_link_libraries(cyclo PRIVATE cyclo_runner)
