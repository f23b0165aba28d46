cmake_minimum_required(VERSION 3.25)
project(qfusion VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Fusion of classical and atom-interferometer accelerometers")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(QFUSION_BUILD_TESTS "Build the Catch2 test suite" ON)
option(QFUSION_BUILD_BENCH "Build the Google Benchmark targets" OFF)
option(QFUSION_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(QFUSION_FUZZ "Build the libFuzzer targets (clang only; tests/fuzz)" OFF)

# No fused multiply-add anywhere: headers of core/ are inlined into sim/ and
# tests/, and their results must match the core's own bits on every target.
add_compile_options(-ffp-contract=off)

# Warnings are errors on every compiler we support (GCC and Clang).
add_library(qfusion_warnings INTERFACE)
target_compile_options(qfusion_warnings INTERFACE
  -Wall -Wextra -Werror -Wshadow -Wconversion -Wno-sign-conversion
  -Wdouble-promotion -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
add_library(qfusion::warnings ALIAS qfusion_warnings)

# ASan + UBSan for the whole build; UBSan findings abort so tests fail on them.
if(QFUSION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(hal)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(platform)

if(QFUSION_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(QFUSION_FUZZ AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/CMakeLists.txt)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()

# Installation layout and cpack -G DEB (platform/packaging, docs/deploy.md).
include(platform/packaging/packaging.cmake)
