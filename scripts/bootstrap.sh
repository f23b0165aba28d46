#!/usr/bin/env bash
# Installs the Debian 12 packages qfusion needs to build, test, run and
# benchmark, cross-build for arm64 / armhf (multiarch) and package -- only the
# ones that are missing. Idempotent: on a machine that
# has everything it only checks, and never touches the network.
#
#   scripts/bootstrap.sh            install what is missing
#   scripts/bootstrap.sh --check    only report; exit 1 if something is missing
set -euo pipefail

PACKAGES=(
  build-essential      # g++ 12, make, libc headers
  cmake                # 3.25
  ninja-build
  clang                # clang 14, for the 'clang' preset
  libeigen3-dev        # core/
  catch2               # tests/ (Catch2 2.13)
  libcli11-dev         # sim/ command line
  libtomlplusplus-dev  # configuration files
  libbenchmark-dev     # tests/bench (Google Benchmark)
  valgrind             # scripts/bench_instructions.sh (callgrind instruction counts)
  python3              # scripts/bench_table.py, sim plots
  python3-numpy
  python3-matplotlib
  python3-canmatrix    # tests/platform/dbc_canmatrix.py: a second reader of the DBC
  slurm-wlm munge      # tests/sim/slurm_test.sh: a single-node Slurm on localhost runs a sharded sweep (scripts/slurm)
  time                 # /usr/bin/time: peak RSS in tests/platform/replay_memory_test.py, scripts/bench_montecarlo.sh
  # platform/linux (the qfusiond Linux backend)
  libgpiod-dev         # libgpiod 1.6 v1 C API (pkg-config libgpiod)
  pkg-config           # find_package(PkgConfig) in platform/linux
  # HIL tests (tests/hil, scripts/hil): Debian 12's own kernel under QEMU/TCG
  qemu-system-x86      # qemu-system-x86_64
  busybox-static       # the initramfs userland
  can-utils            # candump / cansend inside the VM
  gpiod                # gpiodetect / gpioinfo inside the VM
  cpio                 # packs the initramfs
  kmod                 # depmod for the guest modules
  e2fsprogs            # mkfs.ext4 / e2fsck: the power-cut test's disk image
  xz-utils             # unpacks vmlinux and linux-source
  libelf1              # out-of-tree gpio-sim / irq-sim build (with gcc-12, make)
  gcc-12
  make
  # qfusiond's least-privilege code (pkg-config libcap); the fuzz preset
  libcap-dev           # libcap 2.66 (host)
  libclang-rt-14-dev   # libFuzzer runtime for clang 14 (-fsanitize=fuzzer)
  # Cross builds (presets aarch64, armhf; toolchains/) and their tests
  crossbuild-essential-arm64   # aarch64-linux-gnu-g++ 12
  crossbuild-essential-armhf   # arm-linux-gnueabihf-g++ 12
  qemu-user                    # qemu-aarch64 / qemu-arm: CMAKE_CROSSCOMPILING_EMULATOR
  # Packaging (cpack -G DEB, tests/package)
  dpkg-dev             # dpkg-architecture, dpkg-shlibdeps for cpack
  systemd              # systemd-analyze verify, systemd-sysusers (nothing is started)
)

# Target libraries of the cross builds, from Debian multiarch (the
# architectures are added with dpkg --add-architecture first). libc6 and
# libstdc++6 of the target also give qemu-user the matching dynamic loader.
FOREIGN_ARCHES=(arm64 armhf)
FOREIGN_PACKAGES=(libc6 libstdc++6 libgpiod-dev libcap-dev libtomlplusplus-dev)
for arch in "${FOREIGN_ARCHES[@]}"; do
  for pkg in "${FOREIGN_PACKAGES[@]}"; do
    PACKAGES+=("$pkg:$arch")
  done
done

check_only=0
case "${1:-}" in
  --check) check_only=1 ;;
  "") ;;
  *) echo "usage: $0 [--check]" >&2; exit 2 ;;
esac

log() { echo "bootstrap: $*" >&2; }

if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
  log "this script needs a Debian-based system (dpkg-query and apt-get); install by hand:"
  log "  ${PACKAGES[*]}"
  exit 1
fi

HOST_ARCH=$(dpkg --print-architecture)

# Installed? A plain name means the host's architecture (libcap-dev:arm64
# must not satisfy libcap-dev), or "all" for architecture-independent ones.
installed() {
  local pkg=$1 want
  if [[ "$pkg" == *:* ]]; then
    want="installed ${pkg##*:}"
    pkg=${pkg%%:*}
  else
    want="installed $HOST_ARCH|installed all"
  fi
  # Captured first: with pipefail, grep -q closing the pipe early would fail
  # the producer with SIGPIPE and make the check flaky.
  local status
  status=$(dpkg-query -W -f='${db:Status-Status} ${Architecture}\n' "$pkg" 2>/dev/null || true)
  grep -xE "$want" <<<"$status" >/dev/null
}

missing_arches=()
foreign=$(dpkg --print-foreign-architectures)
for arch in "${FOREIGN_ARCHES[@]}"; do
  if [[ "$arch" != "$HOST_ARCH" ]] && ! grep -qx "$arch" <<<"$foreign"; then
    missing_arches+=("$arch")
  fi
done

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! installed "$pkg"; then
    missing+=("$pkg")
  fi
done

if [[ ${#missing[@]} -eq 0 && ${#missing_arches[@]} -eq 0 ]]; then
  log "all ${#PACKAGES[@]} packages present"
  exit 0
fi

[[ ${#missing_arches[@]} -eq 0 ]] || log "architectures not enabled: ${missing_arches[*]}"
log "missing: ${missing[*]}"
if [[ $check_only -eq 1 ]]; then
  exit 1
fi

# Root runs apt-get directly (a bare Debian image has no sudo); anyone else
# needs sudo.
SUDO=()
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO=(sudo)
  else
    log "not root and sudo is not installed; run as root: apt-get install ${missing[*]}"
    exit 1
  fi
fi

export DEBIAN_FRONTEND=noninteractive
for arch in "${missing_arches[@]}"; do
  log "dpkg --add-architecture $arch"
  "${SUDO[@]}" dpkg --add-architecture "$arch"
done
log "apt-get update"
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q
log "installing: ${missing[*]}"
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive \
  apt-get install -y -q --no-install-recommends "${missing[@]}"

# Verify: a package that apt could not install must not pass silently.
still=()
for pkg in "${missing[@]}"; do
  installed "$pkg" || still+=("$pkg")
done
if [[ ${#still[@]} -ne 0 ]]; then
  log "still missing after apt-get install: ${still[*]}"
  exit 1
fi
log "installed: ${missing[*]}"
