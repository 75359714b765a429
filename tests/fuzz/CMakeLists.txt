# libFuzzer targets (the fuzz preset: Clang, CYCLO_SANITIZE=fuzzer-no-link,address,undefined
# for every library). Only the parsers' own files of runner/ are compiled, not the whole
# command line: the targets need no more, and the preset builds in a few minutes.
add_library(cyclo_fuzz_parsers STATIC ${PROJECT_SOURCE_DIR}/runner/study.cpp
            ${PROJECT_SOURCE_DIR}/runner/case_file.cpp ${PROJECT_SOURCE_DIR}/runner/text.cpp)
target_link_libraries(cyclo_fuzz_parsers PUBLIC cyclo_db yaml-cpp)

foreach(target study case series)
  add_executable(fuzz_${target} ${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE cyclo_fuzz_parsers)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${target} PRIVATE CYCLO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
