cmake_minimum_required(VERSION 3.25)
project(cyclo VERSION 0.1.0 DESCRIPTION "Dynamics of cycloidal gearboxes" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CYCLO_WERROR "Treat compiler warnings as errors" ON)
option(CYCLO_NATIVE "Tune for this CPU (-march=native): faster, results no longer portable" OFF)
set(CYCLO_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(CYCLO_FUZZ "Build the libFuzzer targets of tests/fuzz only (Clang; the fuzz preset)" OFF)
option(CYCLO_ENGINE_ONLY "Build the engine and the engine-only golden check only (the clang and aarch64 presets)" OFF)

# MODEL.md §9: results are bit-identical on every x86-64 and aarch64 machine for the same
# flags, so no fused multiply-add contraction, no fast-math, no CPU-specific code unless
# asked for.
set(CYCLO_FP_FLAGS -ffp-contract=off -fno-fast-math)
# On aarch64 Eigen's NEON packets compute a*b+c with a fused instruction whenever the CPU
# has FMA (the __ARM_FEATURE_FMA macro), whatever -ffp-contract says: without the macro they
# multiply, then add, as on x86-64, and the nightly study gives the x86-64 bits.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  list(APPEND CYCLO_FP_FLAGS -U__ARM_FEATURE_FMA)
endif()
add_compile_options(-Wall -Wextra -Wpedantic ${CYCLO_FP_FLAGS})
if(CYCLO_WERROR)
  add_compile_options(-Werror)
endif()
# GCC 12 reports false overlaps and bounds inside std::string at -O3 (GCC bugs 105329,
# 105651, 105746), more of them where a precompiled header changes what is inlined
# ("x" + std::string). Real out-of-bounds accesses are what the ASan build catches.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict -Wno-stringop-overflow -Wno-array-bounds)
endif()
if(CYCLO_NATIVE)
  add_compile_options(-march=native)
endif()
if(CYCLO_SANITIZE)
  add_compile_options(-fsanitize=${CYCLO_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${CYCLO_SANITIZE})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# A cross build needs no library of the target architecture: Eigen is headers, and fmt is
# used header-only from the host's headers, searched after the cross compiler's own
# (-idirafter) so that nothing else of the host's /usr/include comes in.
if(CYCLO_ENGINE_ONLY)
  add_library(fmt::fmt INTERFACE IMPORTED)
  target_compile_definitions(fmt::fmt INTERFACE FMT_HEADER_ONLY)
  target_compile_options(fmt::fmt INTERFACE -idirafter /usr/include)
  add_subdirectory(engine)
  add_subdirectory(tests/golden)
  return()
endif()

find_package(OpenMP REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

# The flags as the compiler sees them, for `cyclo --version` and job provenance.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _cfg)
get_directory_property(_opts COMPILE_OPTIONS)
list(JOIN _opts " " _opts)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_cfg}} ${_opts}" CYCLO_CXX_FLAGS)
set(CYCLO_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
set(CYCLO_YAML_CPP_VERSION "${yaml-cpp_VERSION}")

enable_testing()
add_subdirectory(engine)
add_subdirectory(db)
add_subdirectory(runner)
if(CYCLO_FUZZ)
  add_subdirectory(tests/fuzz)
else()
  add_subdirectory(tests)
endif()
