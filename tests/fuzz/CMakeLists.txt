# libFuzzer targets (the fuzz preset: Clang, CYCLO_SANITIZE=fuzzer-no-link,address,undefined
# for every library). The targets need the parsers of runner/, not the command line: its
# files are left out, so that the preset builds in a few minutes. Any other file of runner/
# is compiled (a new parser file is then in by itself); the targets link only what they use.
file(GLOB CYCLO_FUZZ_RUNNER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/runner/*.cpp)
list(FILTER CYCLO_FUZZ_RUNNER_SOURCES EXCLUDE REGEX
     "/(main|cli|cmd_[a-z_]+|build_info|runner|job|progress|output_file|repro)\\.cpp$")
add_library(cyclo_fuzz_parsers STATIC ${CYCLO_FUZZ_RUNNER_SOURCES})
target_link_libraries(cyclo_fuzz_parsers PUBLIC cyclo_db yaml-cpp spdlog::spdlog CLI11::CLI11
                      OpenMP::OpenMP_CXX)

foreach(target study case series)
  add_executable(fuzz_${target} ${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE cyclo_fuzz_parsers)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${target} PRIVATE CYCLO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
