# wood3d — acquisition-to-mesh appliance for serial microscope sections of wood.
# SPDX-License-Identifier: AGPL-3.0-or-later
cmake_minimum_required(VERSION 3.25)
project(wood3d VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Real hardware backends: each is optional so that a machine without the
# package still builds everything else (the simulated station needs none).
# The backends live in hal/<backend>/ (docs/real-drivers.md).
option(WOOD3D_WITH_LIBCAMERA "Build the libcamera camera backend" ON)
option(WOOD3D_WITH_V4L2 "Build the V4L2 camera backend" ON)
option(WOOD3D_WITH_LIBGPIOD "Build the libgpiod GPIO backend" ON)
option(WOOD3D_BUILD_TESTS "Build the GoogleTest suites" ON)
option(WOOD3D_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(WOOD3D_WERROR "Treat our own warnings as errors" OFF)
option(WOOD3D_FUZZ "Build the libFuzzer harnesses with ASan + UBSan (clang; scripts/fuzz.sh)" OFF)
if(WOOD3D_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Our own code is held to -Wall -Wextra -Wpedantic; third-party headers come in
# through imported targets, which CMake marks as SYSTEM, so they stay quiet.
add_library(wood3d_warnings INTERFACE)
target_compile_options(wood3d_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${WOOD3D_WERROR}>:-Werror>)

# Pixel-exact on every architecture (docs/arm64.md): g++ contracts a*b+c into
# one fused multiply-add by default where the target has the instruction, as
# aarch64 does, and the rounding then differs from amd64's (whose baseline
# x86-64 has no FMA, so nothing to turn off there; not adding the flag keeps
# amd64's compile commands, and its ccache, as they are).
if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|i[3-6]86)$")
  add_compile_options(-ffp-contract=off)
endif()

find_package(Threads REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 QUIET)
find_package(PkgConfig REQUIRED)

add_subdirectory(base)
add_subdirectory(hal)
add_subdirectory(sim)
add_subdirectory(pipeline)
add_subdirectory(mesh)
add_subdirectory(anatomy)
add_subdirectory(acquisition)
add_subdirectory(report)
add_subdirectory(cli)
add_subdirectory(daemon)

if(WOOD3D_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(fuzz)
if(WOOD3D_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# cmake --install and the Debian package (scripts/package.sh).
include(cmake/Install.cmake)
include(cmake/Package.cmake)
