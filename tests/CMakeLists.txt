# One test program per tests/test_*.cpp; every TEST becomes its own ctest entry. The
# programs listed as slow (over a minute under ASan) get the ctest label slow.
include(GoogleTest)
set(CYCLO_SLOW_TEST_PROGRAMS test_spectrum test_drift)
file(GLOB CYCLO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# The programs share one precompiled header (same flags): GoogleTest and the libraries once.
set(_pch_owner "")
foreach(src ${CYCLO_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE cyclo_runner GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CYCLO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CYCLO_EXE="$<TARGET_FILE:cyclo>")
  if(_pch_owner)
    target_precompile_headers(${name} REUSE_FROM ${_pch_owner})
  else()
    set(_pch_owner ${name})
    target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <fmt/format.h> <spdlog/spdlog.h>
                              <cmath> <filesystem> <fstream> <set> <string> <vector>)
  endif()
  set(labels "")
  if(name IN_LIST CYCLO_SLOW_TEST_PROGRAMS)
    set(labels LABELS slow)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${labels})
endforeach()

# Benchmarks: programs, never tests (their figures go into the README); not in a sanitized
# build, which measures nothing and runs no slow test (the golden checks below are slow).
if(CYCLO_SANITIZE)
  set(CYCLO_BENCH_SOURCES "")
else()
  file(GLOB CYCLO_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
endif()
foreach(src ${CYCLO_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_link_libraries(bench_${name} PRIVATE cyclo_runner)
  target_compile_definitions(bench_${name} PRIVATE CYCLO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# The suite does not depend on the caller's environment (tests/command.h clears what cyclo
# reads): test_cli again under a log level that hides summaries, a thread limit, an
# uninstalled locale and a far time zone.
add_test(NAME cli_hostile_environment COMMAND test_cli)
set_tests_properties(cli_hostile_environment PROPERTIES TIMEOUT 600 ENVIRONMENT
  "CYCLO_LOG=warn;OMP_THREAD_LIMIT=1;LC_ALL=tr_TR.UTF-8;LANG=tr_TR.UTF-8;TZ=Pacific/Kiritimati")

# tools/plot, on databases made by the preset's own cyclo.
add_test(NAME plot COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plot.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(plot PROPERTIES TIMEOUT 300 LABELS python
                     ENVIRONMENT "CYCLO_EXE=$<TARGET_FILE:cyclo>")

# tools/report and the nightly history page in headless Chromium, on databases made by the
# preset's own cyclo (two real nightly runs); the README's Python example.
add_test(NAME report COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_report.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(report PROPERTIES TIMEOUT 900 LABELS "python;slow"
                     ENVIRONMENT "CYCLO_EXE=$<TARGET_FILE:cyclo>")

# The nightly study against its golden file: cross-machine reproducibility (MODEL.md §9).
add_test(NAME nightly_golden COMMAND cyclo repro --golden ${PROJECT_SOURCE_DIR}/studies/nightly/golden.csv)
set_tests_properties(nightly_golden PROPERTIES TIMEOUT 600 LABELS slow)
# ... and the same run judged by its ensembles' statistics (what another compiler or
# architecture must pass): a build passes against its own golden file.
add_test(NAME nightly_golden_statistical
         COMMAND cyclo repro --golden ${PROJECT_SOURCE_DIR}/studies/nightly/golden.csv --statistical)
set_tests_properties(nightly_golden_statistical PROPERTIES TIMEOUT 600 LABELS slow)

# The same bits from other compilers and architectures (tests/golden/check.sh): the engine
# alone against the golden file here (what the aarch64 check runs, so a difference there is
# the architecture's), the same program built by Clang (the clang preset), and the engine
# cross-built for aarch64 run under qemu-aarch64 (the aarch64 preset). Exit 77: the
# compiler or qemu is not installed (tools/test installs them), skipped.
if(NOT CYCLO_SANITIZE)
  add_subdirectory(golden)
  set(_golden ${PROJECT_SOURCE_DIR}/studies/nightly/golden.csv)
  set(_check bash ${CMAKE_CURRENT_SOURCE_DIR}/golden/check.sh $<TARGET_FILE:golden_jobs> ${_golden})
  add_test(NAME golden_engine COMMAND ${_check} host $<TARGET_FILE:golden_engine>)
  add_test(NAME golden_clang COMMAND ${_check} clang)
  add_test(NAME golden_aarch64 COMMAND ${_check} aarch64)
  set_tests_properties(golden_engine golden_clang golden_aarch64 PROPERTIES
                       LABELS slow SKIP_RETURN_CODE 77 TIMEOUT 1500 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()

# Fuzzing (tests/fuzz/): the fuzz preset built once (Clang, libFuzzer, ASan + UBSan), then
# each target for a fixed number of inputs from its seeds with a fixed seed, and every input
# of the regression corpus tests/fuzz/regressions/ (tests/fuzz/run.sh). Exit 77: no Clang.
add_test(NAME fuzz_build COMMAND bash -c [=[
command -v clang++ >/dev/null || { echo "skipped: clang++ is not installed (tools/test installs it)"; exit 77; }
source tools/setup.sh && cyclo_build fuzz]=])
set_tests_properties(fuzz_build PROPERTIES FIXTURES_SETUP fuzz LABELS slow SKIP_RETURN_CODE 77
                     TIMEOUT 1500 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
foreach(target study case series)
  add_test(NAME fuzz_${target} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh
                                       ${PROJECT_SOURCE_DIR}/build/fuzz ${target} --runs 2000)
  set_tests_properties(fuzz_${target} PROPERTIES FIXTURES_REQUIRED fuzz LABELS slow TIMEOUT 900
                       SKIP_RETURN_CODE 77)
endforeach()

# End to end on a real Slurm: a private single-node cluster (installs slurm-wlm and munge
# when missing, needs root; exit 77 = skipped), a job array and its merge job.
add_test(NAME slurm_integration
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/integration.sh $<TARGET_FILE:cyclo>)
set_tests_properties(slurm_integration PROPERTIES LABELS slow SKIP_RETURN_CODE 77 TIMEOUT 900
                     RUN_SERIAL TRUE)

# MODEL.md §9: stored numbers come from IEEE basic operations, sqrt and engine/detmath only;
# glibc's transcendentals pick code paths by CPU features, so cyclo must not import them.
add_test(NAME no_libm_transcendentals COMMAND sh -c [=[
symbols=$(nm -D --undefined-only "$1" | awk '{print $NF}') || exit 1
case "$symbols" in *@GLIBC_*) ;; *) echo "nm lists no glibc imports of $1"; exit 1 ;; esac
found=$(printf '%s\n' "$symbols" | grep -E '^(__)?(a?(sin|cos|tan)h?|atan2|sincos|exp|exp2|exp10|expm1|log|log2|log10|log1p|pow|cbrt|hypot|erfc?|lgamma|tgamma)[fl]?(_finite)?(@|$)|^_ZGV.*_(sin|cos|tan|atan2|exp|log|pow)f?(@|$)')
[ -z "$found" ] || { echo "$1 imports libm transcendentals (use engine/detmath):"; echo "$found"; exit 1; }
]=] sh $<TARGET_FILE:cyclo>)

# tools/setup.sh's stamp of the source state: a stale build is always rebuilt.
add_test(NAME setup_stamp COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/setup_stamp.sh ${PROJECT_SOURCE_DIR})
