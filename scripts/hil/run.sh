#!/usr/bin/env bash
# scripts/hil/run.sh [BUILD_DIR]
#
# The HIL test run: prepares (or reuses) the cached guest kernel, packs an
# initramfs with the project's binaries from BUILD_DIR (default build/host)
# and the tests of tests/hil, boots Debian 12's kernel under
# qemu-system-x86_64 (TCG) and maps the in-VM result to the exit code:
#   0   every in-VM check passed
#   1   a check failed (the serial log names it)
#   77  skipped: QEMU cannot run here (a tool is missing, or qemu cannot
#       start a VM on this machine) -- printed loudly; scripts/test.sh fails
#       on it under CI=true. A failed guest preparation is a failure (1).
#   124 timed out
# Environment:
#   QFUSION_HIL_CACHE  cache root (default ~/.cache/qfusion-hil)
#   HIL_LOG            serial log path (default BUILD_DIR/hil/serial.log)
#   HIL_TIMEOUT        whole-VM timeout in s (default 600)
#   HIL_TESTS          space-separated subset of tests/hil/t*.sh names
#   HIL_ACCEL          QEMU accelerator (default tcg; "kvm" if you have it)
#   HIL_ICOUNT         QEMU -icount (default shift=1,sleep=off: the guest's
#                      clock counts instructions, 2 ns each, and skips idle
#                      time; "off": the host's real time). With it the host's
#                      load cannot move the guest's timing: a host stall
#                      stops the guest's clock too, where under real time it
#                      delayed the simulated sensors' edges and frames by up
#                      to 100+ ms (ambiguous shots at 4 kHz, a readout before
#                      its edge); the CPU and latency the tests measure are
#                      the guest's instructions, the same on every run.
#   HIL_APPEND         extra kernel command line (e.g. hil.dmesg)
set -uo pipefail
export HIL_ICOUNT=${HIL_ICOUNT-shift=1,sleep=off}
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
BUILD=$(cd "${1:-$ROOT/build/host}" && pwd) || { echo "hil/run: no build dir ${1:-build/host}" >&2; exit 1; }
OUTDIR=$BUILD/hil
mkdir -p "$OUTDIR"
LOG=${HIL_LOG:-$OUTDIR/serial.log}
now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
secs() { awk -v a="$1" -v b="$(now_ms)" 'BEGIN { printf "%.1f", (b - a) / 1000 }'; }
T0=$(now_ms)

skip() {
  echo "" >&2
  echo "############################################################" >&2
  echo "## HIL SKIPPED: $*" >&2
  echo "## (the HIL tests need qemu-system-x86_64 and the Debian kernel packages)" >&2
  echo "############################################################" >&2
  exit 77
}

command -v qemu-system-x86_64 >/dev/null 2>&1 || skip "qemu-system-x86_64 not found (scripts/bootstrap.sh installs qemu-system-x86)"
for t in busybox cpio depmod candump gpiodetect; do
  command -v "$t" >/dev/null 2>&1 || skip "$t not found (scripts/bootstrap.sh installs it)"
done
# The binaries: QFUSION_HIL_BINS (':'-separated paths, set by ctest), else
# found by name under BUILD_DIR.
BINS=()
if [[ -n "${QFUSION_HIL_BINS:-}" ]]; then
  IFS=: read -r -a BINS <<< "$QFUSION_HIL_BINS"
else
  for b in qfusiond qfusion-sim-feed qfusion-replay qfusion-hil-check qfusion-hil-echo qfusion-hil-raw-echo qfusion-hil-alloc-probe \
           libqfusion_hil_alloc_count.so qfusion-monitor; do
    p=$(find "$BUILD" -type f -name "$b" -perm -u+x 2>/dev/null | head -n1)
    [[ -n "$p" ]] && BINS+=("$p")
  done
fi
for b in qfusiond qfusion-sim-feed qfusion-hil-check qfusion-hil-echo qfusion-hil-raw-echo; do
  found=0
  for p in "${BINS[@]}"; do [[ $(basename "$p") == "$b" && -x "$p" ]] && found=1; done
  [[ $found -eq 1 ]] || { echo "hil/run: $b not built in $BUILD (build first)" >&2; exit 1; }
done

# 1. Guest kernel (cached by package version).
tp=$(now_ms)
if ! ENTRY=$("$HERE/prepare.sh"); then
  # A machine with QEMU and the Debian archive can prepare the guest: a
  # failure here (download, module build, a patch that no longer applies) is
  # a broken HIL layer, not a machine that cannot run it.
  echo "hil/run: FAILED: the guest kernel could not be prepared (scripts/hil/prepare.sh, log above)" >&2
  exit 1
fi
tp=$(secs "$tp")

# 2. Initramfs.
IMG=$OUTDIR/initramfs.cpio
args=()
for p in "${BINS[@]}"; do args+=(--bin "$p"); done
sel=${HIL_TESTS:-}
for t in "$ROOT"/tests/hil/t*.sh; do
  name=$(basename "$t")
  if [[ -n "$sel" && " $sel " != *" $name "* && " $sel " != *" ${name%.sh} "* ]]; then continue; fi
  args+=(--test "$t")
done
for d in "$ROOT"/tests/hil/lib.sh "$ROOT"/tests/hil/*.toml; do args+=(--data "$d"); done
"$HERE/mkinitramfs.sh" "$ENTRY" "$IMG" "${args[@]}" || exit 1

# 3. Boot. isa-debug-exit: qemu's status = (code << 1) | 1: 1 = all passed, 3 = failures.
. "$HERE/vm.sh"
hil_qemu_cmd "$ENTRY" "$IMG" "${HIL_APPEND:-}"
tb=$(now_ms)
timeout --foreground -k 5 "${HIL_TIMEOUT:-600}" "${HIL_QEMU[@]}" </dev/null > "$LOG" 2>&1 &
QPID=$!
tail -n +1 -f --pid=$QPID "$LOG" 2>/dev/null &
TPID=$!
wait $QPID
rc=$?
sleep 0.2; kill $TPID 2>/dev/null; wait $TPID 2>/dev/null
tb=$(secs "$tb")
total=$(secs "$T0")

# Measurements printed by the in-VM tests.
grep -E '^(MEASURE|HIL_RESULT)' "$LOG" > "$OUTDIR/measurements.txt" 2>/dev/null || true
echo "hil/run: prepare ${tp} s, VM ${tb} s, total ${total} s; serial log $LOG" >&2

case $rc in
  1) if grep -q '^HIL_RESULT: .* fail=0 ' "$LOG"; then echo "hil/run: PASSED" >&2; exit 0; fi
     echo "hil/run: debug-exit said pass but no clean HIL_RESULT line" >&2; exit 1 ;;
  3) echo "hil/run: FAILED in the VM:" >&2; grep '^FAIL' "$LOG" >&2; exit 1 ;;
  124|137) echo "hil/run: timed out after ${HIL_TIMEOUT:-600} s" >&2; exit 124 ;;
  *) if grep -qiE 'could not access KVM|failed to initialize kvm|Could not allocate dynamic translator buffer' "$LOG"; then
       skip "qemu-system-x86_64 cannot run here: $(head -n 3 "$LOG" | tr '\n' ' ')"
     fi
     echo "hil/run: qemu exited with $rc before reporting (panic? init died?)" >&2; tail -n 30 "$LOG" >&2; exit 2 ;;
esac
