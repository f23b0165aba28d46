#!/usr/bin/env bash
# scripts/hil/powercut.sh [BUILD_DIR] [CUTS=8] [SEED=20261217]
#
# THE POWER-CUT TEST (docs/checkpoints.md). The HIL guest (Debian 12's
# kernel under qemu-system-x86_64, scripts/hil/) boots with an ext4 file
# system on a virtio disk image made here with mkfs.ext4; qfusiond (sim
# backend, real time) checkpoints to it every 0.25 s with a slowed writer
# (tests/hil/powercut_guest.sh). The host kills qemu with SIGKILL at a
# random moment (fixed seed) after the daemon's first checkpoint of the
# boot: no guest shutdown, no sync -- whatever the guest had not handed to
# its disk is lost, as in a power cut (what it had handed to the disk is in
# the image file: the host's page cache survives qemu). CUTS times, then a
# last boot that stops cleanly. After every cut, the next boot must find:
#   - DIR/checkpoint valid and resumable (qfusiond --check-checkpoint: 0);
#   - its sequence >= the newest "checkpoint #N on disk" the daemon logged
#     before the cut (that line comes after fsync of the file AND of the
#     directory: without the first the file can be empty after the cut,
#     without the second the rename can be lost and an older one found);
#   - the daemon resuming from exactly that checkpoint, not starting fresh;
#   - no checkpoint.bad (nothing refused).
# At the end the image must pass e2fsck -fn.
# Exit: 0 passed, 1 failed, 77 only when qemu-system-x86_64 is absent.
# Environment: QFUSION_HIL_BINS (qfusiond's path, set by ctest; else found
# under BUILD_DIR), QFUSION_HIL_CACHE, HIL_ACCEL, HIL_APPEND (as run.sh),
# PC_BOOT_TIMEOUT (s per boot, default 120). Logs: BUILD_DIR/hil-powercut/.
set -uo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
BUILD=$(cd "${1:-$ROOT/build/host}" && pwd) || { echo "powercut: no build dir ${1:-build/host}" >&2; exit 1; }
CUTS=${2:-8}
SEED=${3:-20261217}
OUT=$BUILD/hil-powercut
BOOT_TIMEOUT=${PC_BOOT_TIMEOUT:-120}  # s per boot, for a loaded 2-core host
mkdir -p "$OUT"
T0=$(date +%s.%N)
elapsed() { awk -v a="$T0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f s", b - a }'; }

QPID=
fail() {
  echo "powercut: FAIL: $*" >&2
  [[ -n "$QPID" ]] && kill -KILL "$QPID" 2>/dev/null
  [[ -n "${LOG:-}" && -e "$LOG" ]] && { echo "--- $LOG (last 40 lines)" >&2; tail -n 40 "$LOG" >&2; }
  exit 1
}

if ! command -v qemu-system-x86_64 >/dev/null 2>&1; then
  echo "############################################################" >&2
  echo "## POWER-CUT TEST SKIPPED: qemu-system-x86_64 not found" >&2
  echo "## (scripts/bootstrap.sh installs qemu-system-x86)" >&2
  echo "############################################################" >&2
  exit 77
fi
# With qemu present everything else must be there: a missing piece fails.
for t in mkfs.ext4 e2fsck truncate busybox cpio depmod; do
  command -v "$t" >/dev/null 2>&1 || fail "$t not found (scripts/bootstrap.sh installs it)"
done
Q=
IFS=: read -r -a bins <<< "${QFUSION_HIL_BINS:-}"
for p in "${bins[@]}"; do [[ $(basename "$p") == qfusiond ]] && Q=$p; done
[[ -n "$Q" ]] || Q=$(find "$BUILD" -type f -name qfusiond -perm -u+x 2>/dev/null | head -n1)
[[ -n "$Q" && -x "$Q" ]] || fail "qfusiond not built in $BUILD"

ENTRY=$("$HERE/prepare.sh") || fail "the guest kernel could not be prepared (scripts/hil/prepare.sh)"
echo "powercut: guest kernel ready at $(elapsed)" >&2
[[ -e "$ENTRY/modules/lib/modules/$(cat "$ENTRY/kversion")/kernel/fs/ext4/ext4.ko" ]] ||
  fail "$ENTRY has no ext4 module (a cache entry of an older layout?)"
IMG=$OUT/initramfs.cpio
"$HERE/mkinitramfs.sh" "$ENTRY" "$IMG" --bin "$Q" \
  --data "$ROOT/tests/hil/lib.sh" --data "$ROOT/tests/hil/powercut_guest.sh" || fail "mkinitramfs"

# A fresh file system. lazy_*_init=0: no background initialisation writes
# in the guest.
DISK=$OUT/state.img
rm -f "$DISK"
truncate -s 64M "$DISK" || fail "truncate $DISK"
mkfs.ext4 -q -F -L qfusion-state -E lazy_itable_init=0,lazy_journal_init=0 "$DISK" || fail "mkfs.ext4 $DISK"

. "$HERE/vm.sh"
# boot K [last]: starts the VM in the background (QPID), serial log LOG.
boot() {
  LOG=$OUT/boot$1.log
  hil_qemu_cmd "$ENTRY" "$IMG" "hil.run=powercut_guest.sh hil.boot=$1${2:+ hil.last=1} ${HIL_APPEND:-}" \
    -drive "file=$DISK,format=raw,if=virtio,cache=writeback"
  "${HIL_QEMU[@]}" </dev/null >"$LOG" 2>&1 &
  QPID=$!
}
# wait_log REGEX: until the serial log has a matching line (or qemu is gone).
wait_log() {
  local k
  for k in $(seq 1 $((BOOT_TIMEOUT * 20))); do
    grep -qE "$1" "$LOG" 2>/dev/null && return 0
    kill -0 "$QPID" 2>/dev/null || return 1
    sleep 0.05
  done
  return 1
}
# The serial console ends lines with CR LF: TXT is LOG without the CRs.
cleaned() { TXT=${LOG%.log}.txt; tr -d '\r' < "$LOG" > "$TXT"; }
last_on_disk() { sed -n 's/^qfusiond: checkpoint #\([0-9]*\) on disk.*/\1/p' "$TXT" | tail -n1; }
field() { sed -n "s/^PC_CHECK $1 //p" "$TXT" | head -n1; }

# check_boot K: what boot K found of boot K-1's checkpoints.
prev_disk=0 tmp_left=0 lag0=0 lag1=0
check_boot() {
  local k=$1 rc seq
  cleaned
  grep -q '^PC_FAIL' "$TXT" && fail "boot $k: $(grep '^PC_FAIL' "$TXT")"
  if [[ $k -eq 1 ]]; then
    grep -q "no checkpoint at /mnt/state/checkpoint: starting fresh" "$TXT" || fail "boot 1 did not start fresh"
    return
  fi
  rc=$(sed -n 's/^PC_CHECK_RC //p' "$TXT")
  [[ "$rc" == 0 && "$(field valid)" == yes ]] ||
    fail "boot $k: the checkpoint left by cut $((k - 1)) is not valid (--check-checkpoint exit '$rc'): $(grep '^PC_CHECK' "$TXT" | tr '\n' ' ')"
  seq=$(field sequence)
  [[ "$seq" =~ ^[0-9]+$ ]] || fail "boot $k: no sequence in the check"
  [[ $seq -ge $prev_disk ]] ||
    fail "boot $k: checkpoint #$seq on disk, but boot $((k - 1)) had logged #$prev_disk on disk before the cut (lost write)"
  (( seq == prev_disk ? ++lag0 : ++lag1 ))
  grep -q "^qfusiond: resumed from checkpoint /mnt/state/checkpoint: .*checkpoint #$seq\$" "$TXT" ||
    fail "boot $k did not resume from checkpoint #$seq: $(grep -E '^qfusiond: (resumed|no checkpoint|checkpoint refused)' "$TXT")"
  grep -q '^PC_FILES.*checkpoint\.bad' "$TXT" && fail "boot $k: a checkpoint was refused (checkpoint.bad)"
  grep -q '^PC_FILES.*checkpoint\.tmp' "$TXT" && tmp_left=$((tmp_left + 1))
}

RANDOM=$SEED
delays=()
for k in $(seq 1 "$CUTS"); do
  boot "$k"
  wait_log '^qfusiond: checkpoint #[0-9]+ on disk' || fail "boot $k: no checkpoint written"
  d=$((RANDOM % 1500))
  delays+=("$d")
  sleep "$(printf '%d.%03d' $((d / 1000)) $((d % 1000)))"
  kill -KILL "$QPID" 2>/dev/null || fail "boot $k: qemu was gone before the cut"
  wait "$QPID" 2>/dev/null
  st=$?
  [[ $st -eq 137 ]] || fail "boot $k: qemu ended with $st, not by the SIGKILL (137)"
  QPID=
  check_boot "$k"
  prev_disk=$(last_on_disk "$LOG")
  echo "powercut: cut $k at +$d ms after the boot's first checkpoint; #$prev_disk logged on disk before it; at $(elapsed)" >&2
done
k=$((CUTS + 1))
boot "$k" last
wait "$QPID"
st=$?
QPID=
[[ $st -eq 1 ]] || fail "last boot: qemu exit $st (1 = the guest passed)"
check_boot "$k"
grep -q '^PC_STOP_RC 0' "$TXT" || fail "last boot: qfusiond did not stop cleanly"
e2fsck -fn "$DISK" >"$OUT/e2fsck.log" 2>&1 || fail "e2fsck -fn: the file system is damaged: $(tail -n 5 "$OUT/e2fsck.log")"

echo "power-cut test: $CUTS cuts (at +${delays[*]} ms), each ended by SIGKILL;" \
  "after every one the checkpoint was valid and resumed, never older than the last logged on disk" \
  "(equal $lag0, one newer $lag1); $tmp_left cuts left a checkpoint.tmp; e2fsck clean;" \
  "$(elapsed)"
