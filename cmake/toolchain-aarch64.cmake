# Cross build for arm64 (aarch64) on an amd64 Debian 12 machine, with Debian's
# crossbuild-essential-arm64 and a sysroot of the arm64 -dev packages made by
# scripts/cross-arm64.sh (mmdebstrap --variant=extract; docs/arm64.md).
#   cmake -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64.cmake -DWOOD3D_SYSROOT=DIR ...
# ctest runs the arm64 test programs under qemu-user (CMAKE_CROSSCOMPILING_EMULATOR).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

# The sysroot: a cache variable (or WOOD3D_SYSROOT in the environment). CMake
# reads this file again for every try_compile, where only the environment and
# CMAKE_TRY_COMPILE_PLATFORM_VARIABLES carry it.
if(NOT WOOD3D_SYSROOT AND DEFINED ENV{WOOD3D_SYSROOT})
  set(WOOD3D_SYSROOT "$ENV{WOOD3D_SYSROOT}")
endif()
if(NOT WOOD3D_SYSROOT OR NOT EXISTS "${WOOD3D_SYSROOT}/usr/lib/aarch64-linux-gnu")
  message(FATAL_ERROR "toolchain-aarch64: WOOD3D_SYSROOT='${WOOD3D_SYSROOT}' is not an arm64 sysroot "
    "(make one with scripts/cross-arm64.sh)")
endif()
set(WOOD3D_SYSROOT "${WOOD3D_SYSROOT}" CACHE PATH "arm64 sysroot (scripts/cross-arm64.sh)")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES WOOD3D_SYSROOT)

set(CMAKE_SYSROOT "${WOOD3D_SYSROOT}")
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

# Libraries, headers and CMake packages from the sysroot only; programs (the
# build's tools: pkg-config, python3, bash) from the host.
set(CMAKE_FIND_ROOT_PATH "${WOOD3D_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# pkg-config reads the sysroot's .pc files only and prefixes their paths.
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${WOOD3D_SYSROOT}")
set(ENV{PKG_CONFIG_LIBDIR}
  "${WOOD3D_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${WOOD3D_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")

# The arm64 programs run under qemu-user: ctest's tests, gtest's test
# discovery, anything CMake runs at build time through the emulator.
find_program(WOOD3D_QEMU_AARCH64 qemu-aarch64-static REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR "${WOOD3D_QEMU_AARCH64};-L;${WOOD3D_SYSROOT}")
