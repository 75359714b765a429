# One test program per tests/test_*.cpp; every TEST becomes its own ctest entry. The
# programs listed as slow (over a minute under ASan) get the ctest label slow.
include(GoogleTest)
set(CYCLO_SLOW_TEST_PROGRAMS test_spectrum)
file(GLOB CYCLO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${CYCLO_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE cyclo_runner GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CYCLO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CYCLO_EXE="$<TARGET_FILE:cyclo>")
  set(labels "")
  if(name IN_LIST CYCLO_SLOW_TEST_PROGRAMS)
    set(labels LABELS slow)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${labels})
endforeach()

# Benchmarks: programs, never tests (their figures go into the README).
file(GLOB CYCLO_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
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
set_tests_properties(report PROPERTIES TIMEOUT 300 LABELS python
                     ENVIRONMENT "CYCLO_EXE=$<TARGET_FILE:cyclo>")

# The nightly study against its golden file: cross-machine reproducibility (MODEL.md §9).
add_test(NAME nightly_golden COMMAND cyclo repro --golden ${PROJECT_SOURCE_DIR}/studies/nightly/golden.csv)
set_tests_properties(nightly_golden PROPERTIES TIMEOUT 600 LABELS slow)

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
