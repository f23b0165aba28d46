# Cross build for 32-bit ARMv7 hard-float boards (Raspberry Pi OS 32-bit,
# Debian armhf):
#   cmake --preset armhf   (build/armhf, tests under qemu-arm)
# Debian 12 armhf has a 32-bit time_t and libgpiod 1.6 is built that way:
# do not add -D_TIME_BITS=64 (struct gpiod_line_event holds a timespec).
set(QFUSION_CROSS_TRIPLET arm-linux-gnueabihf)
set(QFUSION_CROSS_PROCESSOR armv7l)
set(QFUSION_CROSS_QEMU qemu-arm)
set(QFUSION_CROSS_DEB_ARCH armhf)

# GCC notes every std::span passed by value ("parameter passing ... changed in
# GCC 7.1", -Wpsabi): informational for code mixed with pre-7.1 objects,
# which this build never links.
set(CMAKE_CXX_FLAGS_INIT "-Wno-psabi")
include(${CMAKE_CURRENT_LIST_DIR}/linux-gnu-cross.cmake)
