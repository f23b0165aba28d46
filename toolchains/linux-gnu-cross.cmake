# Shared part of the Debian cross toolchain files (included by
# aarch64-linux-gnu.cmake and arm-linux-gnueabihf.cmake, which set
# QFUSION_CROSS_TRIPLET, QFUSION_CROSS_PROCESSOR and QFUSION_CROSS_QEMU).
#
# Compilers: Debian's crossbuild-essential-<arch> (<triplet>-gcc / -g++).
# Target libraries: Debian multiarch (dpkg --add-architecture <arch>, then
# libgpiod-dev:<arch>, libcap-dev:<arch>, libtomlplusplus-dev:<arch>, which
# pull libc6:<arch>), i.e. /usr/lib/<triplet>; the cross toolchain's own
# libc (for linking) lives in /usr/<triplet>.
# Tests: ctest runs the target binaries through qemu-user.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR ${QFUSION_CROSS_PROCESSOR})
set(CMAKE_LIBRARY_ARCHITECTURE ${QFUSION_CROSS_TRIPLET})

set(CMAKE_C_COMPILER ${QFUSION_CROSS_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${QFUSION_CROSS_TRIPLET}-g++)

# Search the target's directories for libraries, headers and CMake packages,
# never the host's; programs (pkg-config, python, qemu) come from the host.
# "/" stays in the root path for the architecture-independent packages
# (Eigen, CLI11, Catch2 under /usr/share and /usr/lib/cmake); with
# CMAKE_LIBRARY_ARCHITECTURE set, CMake looks in /usr/lib/<triplet>, never in
# /usr/lib/x86_64-linux-gnu.
set(CMAKE_FIND_ROOT_PATH /usr/${QFUSION_CROSS_TRIPLET} /)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# Host package registries and host-only prefixes stay out.
set(CMAKE_FIND_USE_PACKAGE_REGISTRY OFF)
set(CMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY OFF)

# pkg-config sees ONLY the target's .pc files: PKG_CONFIG_LIBDIR replaces the
# default search path (which would include /usr/lib/x86_64-linux-gnu/pkgconfig)
# and PKG_CONFIG_PATH, which would be searched first, is cleared. No
# PKG_CONFIG_SYSROOT_DIR: multiarch .pc files already carry real paths.
# tests/cross checks at configure time that libgpiod resolved to the target.
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${QFUSION_CROSS_TRIPLET}/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
unset(ENV{PKG_CONFIG_SYSROOT_DIR})

# qemu-user runs the tests (also Catch2's test discovery at build time).
# No "-L /usr/<triplet>": that prefix holds the cross toolchain's libc6
# (2.36-8cross1), whose dynamic loader then reads the host's ld.so.cache and
# loads the multiarch libc6:<arch> (2.36-9+debXXuN) next to it. A loader and
# libc of different builds share private structures: pthread_create looped
# forever walking the loader's stack cache (every Monte Carlo test hung).
# Without -L the binary's own interpreter, /lib/ld-linux-*.so.*, comes from
# libc6:<arch>: loader and libc match, as on the board.
find_program(QFUSION_QEMU ${QFUSION_CROSS_QEMU} REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR ${QFUSION_QEMU})

# platform/packaging/packaging.cmake: the Debian architecture of the .deb.
set(QFUSION_DEB_ARCH ${QFUSION_CROSS_DEB_ARCH})
