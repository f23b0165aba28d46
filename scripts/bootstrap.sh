#!/usr/bin/env bash
# Installs the Debian 12 packages qfusion needs to build, test, run and
# benchmark, cross-build for arm64 / armhf (multiarch) and package -- only the
# ones that are missing. Idempotent: on a machine that
# has everything it only checks, and never touches the network.
#
#   scripts/bootstrap.sh [SET...]          install what is missing (default: all)
#   scripts/bootstrap.sh --check [SET...]  only report; exit 1 if something is missing
#   scripts/bootstrap.sh --list [SET...]   print the set's packages, one per line
# SET: run, results, bench, test (= all); see below.
set -euo pipefail

# The packages by purpose. A set names what one job needs on a bare Debian 12
# machine; `all` (the default) is every set, what scripts/test.sh needs.
#   run      configure the host preset and build qfusion-sim (scripts/run.sh)
#   results  run + the Python plotting stack (scripts/make_results.sh)
#   bench    run + Google Benchmark, callgrind, GNU time (scripts/bench*.sh)
#   test     everything below: the whole test run (scripts/test.sh)
SET_RUN=(
  build-essential      # g++ 12, make, libc headers
  cmake                # 3.25
  ninja-build
  pkg-config           # find_package(PkgConfig) in platform/linux
  libeigen3-dev        # core/
  catch2               # tests/ (Catch2 2.13): the host preset configures them
  libcli11-dev         # sim/ and platform/app command lines
  libtomlplusplus-dev  # configuration files
  libgpiod-dev         # platform/linux: libgpiod 1.6 v1 C API (pkg-config libgpiod)
  libcap-dev           # platform/linux: least privilege (libcap 2.66)
)
SET_PYTHON=(
  python3              # scripts/bench_table.py, sim plots
  python3-numpy
  python3-matplotlib
)
SET_BENCH_TOOLS=(
  libbenchmark-dev     # tests/bench (Google Benchmark)
  valgrind             # scripts/bench_instructions.sh (callgrind instruction counts)
  time                 # /usr/bin/time: peak RSS in tests/platform/replay_memory_test.py, scripts/bench_montecarlo.sh
)
SET_TEST_TOOLS=(
  clang                # clang 14, for the 'clang' preset
  libclang-rt-14-dev   # libFuzzer runtime for clang 14 (-fsanitize=fuzzer): the fuzz preset
  python3-canmatrix    # tests/platform/dbc_canmatrix.py: a second reader of the DBC
  can-utils            # candump / log2asc: tests/platform, and inside the HIL VM
  # Packaging (cpack -G DEB, tests/package)
  dpkg-dev             # dpkg-architecture, dpkg-shlibdeps for cpack
  systemd              # systemd-analyze verify, systemd-sysusers (nothing is started)
  libncurses-dev       # qfusion-monitor's terminal view (platform/monitor; built only where found)
  tmux                 # tests/platform/monitor_tmux_test.sh: the monitor in a real terminal
  slurm-wlm            # tests/sim/slurm_test.sh: a single-node Slurm on localhost runs a sharded sweep (scripts/slurm)
  munge                # Slurm's authentication, started by the same test
)
SET_HIL=(
  # HIL tests (tests/hil, scripts/hil): Debian 12's own kernel under QEMU/TCG
  qemu-system-x86      # qemu-system-x86_64
  busybox-static       # the initramfs userland
  gpiod                # gpiodetect / gpioinfo inside the VM
  cpio                 # packs the initramfs
  kmod                 # depmod for the guest modules
  e2fsprogs            # mkfs.ext4 / e2fsck: the power-cut test's disk image
  xz-utils             # unpacks vmlinux and linux-source
  libelf1              # out-of-tree gpio-sim / irq-sim build (with gcc-12, make)
  gcc-12
  make
)
SET_CROSS=(
  # Cross builds (presets aarch64, armhf; toolchains/) and their tests
  crossbuild-essential-arm64   # aarch64-linux-gnu-g++ 12
  crossbuild-essential-armhf   # arm-linux-gnueabihf-g++ 12
  qemu-user                    # qemu-aarch64 / qemu-arm: CMAKE_CROSSCOMPILING_EMULATOR
)
# Target libraries of the cross builds, from Debian multiarch (the
# architectures are added with dpkg --add-architecture first). libc6 and
# libstdc++6 of the target also give qemu-user the matching dynamic loader.
CROSS_ARCHES=(arm64 armhf)
FOREIGN_PACKAGES=(libc6 libstdc++6 libgpiod-dev libcap-dev libtomlplusplus-dev)

usage() {
  echo "usage: $0 [--check] [--list] [run|results|bench|test|all]..." >&2
  exit 2
}

check_only=0
list_only=0
sets=()
for a in "$@"; do
  case "$a" in
    --check) check_only=1 ;;
    --list) list_only=1 ;;
    run|results|bench|test|all) sets+=("$a") ;;
    *) usage ;;
  esac
done
[[ ${#sets[@]} -gt 0 ]] || sets=(all)

PACKAGES=()
FOREIGN_ARCHES=()
for set in "${sets[@]}"; do
  case "$set" in
    run) PACKAGES+=("${SET_RUN[@]}") ;;
    results) PACKAGES+=("${SET_RUN[@]}" "${SET_PYTHON[@]}") ;;
    bench) PACKAGES+=("${SET_RUN[@]}" "${SET_PYTHON[@]}" "${SET_BENCH_TOOLS[@]}") ;;
    test|all)
      PACKAGES+=("${SET_RUN[@]}" "${SET_PYTHON[@]}" "${SET_BENCH_TOOLS[@]}" "${SET_TEST_TOOLS[@]}" \
                 "${SET_HIL[@]}" "${SET_CROSS[@]}")
      FOREIGN_ARCHES=("${CROSS_ARCHES[@]}") ;;
  esac
done
for arch in "${FOREIGN_ARCHES[@]}"; do
  for pkg in "${FOREIGN_PACKAGES[@]}"; do
    PACKAGES+=("$pkg:$arch")
  done
done
# Each package once, in the order first named.
mapfile -t PACKAGES < <(printf '%s\n' "${PACKAGES[@]}" | awk '!seen[$0]++')

if [[ $list_only -eq 1 ]]; then
  printf '%s\n' "${PACKAGES[@]}"
  exit 0
fi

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
