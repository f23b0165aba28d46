# Cross build for 64-bit ARM boards (Raspberry Pi 4/5 with a 64-bit OS):
#   cmake --preset aarch64   (build/aarch64, tests under qemu-aarch64)
# Needs crossbuild-essential-arm64, qemu-user and the :arm64 -dev packages
# (scripts/bootstrap.sh installs them).
set(QFUSION_CROSS_TRIPLET aarch64-linux-gnu)
set(QFUSION_CROSS_PROCESSOR aarch64)
set(QFUSION_CROSS_QEMU qemu-aarch64)
set(QFUSION_CROSS_DEB_ARCH arm64)
include(${CMAKE_CURRENT_LIST_DIR}/linux-gnu-cross.cmake)
