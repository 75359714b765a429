# One test program per tests/test_*.cpp; every TEST becomes its own ctest entry.
include(GoogleTest)
file(GLOB CYCLO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${CYCLO_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE cyclo_runner GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CYCLO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CYCLO_EXE="$<TARGET_FILE:cyclo>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# Benchmarks: programs, never tests (their figures go into the README).
file(GLOB CYCLO_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
foreach(src ${CYCLO_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_link_libraries(bench_${name} PRIVATE cyclo_runner)
endforeach()
