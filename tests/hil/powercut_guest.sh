# One boot of the power-cut test (scripts/hil/powercut.sh), run by /init
# for hil.run=powercut_guest.sh. The host reads the serial console:
#   PC: boot K            which boot this is (hil.boot=K)
#   PC_CHECK ...          qfusiond --check-checkpoint of what survived, and
#   PC_CHECK_RC N         its exit code (0: valid and would be resumed)
#   PC_FILES ...          the names in the state directory (checkpoint.tmp
#                         left by a cut mid-write, checkpoint.bad if refused)
#   qfusiond: ...         the daemon's stderr, straight to the console: the
#                         start-up line and, with the test-only trace, one
#                         "checkpoint #N on disk" line per completed write
# then it keeps qfusiond running until the host kills the VM. With
# hil.last=1 (the last boot) it stops qfusiond cleanly after the start-up
# line instead, prints its log, unmounts, and returns (init reports
# PASS/FAIL through isa-debug-exit).
. /hil-data/lib.sh
M=/lib/modules/$(uname -r)/kernel
arg() { tr ' ' '\n' < /proc/cmdline | sed -n "s/^hil\.$1=//p"; }
BOOT=$(arg boot)
echo "PC: boot $BOOT at $(cut -d' ' -f1 /proc/uptime) s"

for m in drivers/virtio/virtio_ring.ko drivers/virtio/virtio.ko \
         drivers/virtio/virtio_pci_legacy_dev.ko drivers/virtio/virtio_pci_modern_dev.ko \
         drivers/virtio/virtio_pci.ko drivers/block/virtio_blk.ko \
         lib/crc16.ko fs/mbcache.ko fs/jbd2/jbd2.ko crypto/crc32c_generic.ko fs/ext4/ext4.ko; do
  insmod "$M/$m" || { echo "PC_FAIL: insmod $m"; exit 1; }
done
wait_for test -b /dev/vda || { echo "PC_FAIL: no /dev/vda"; exit 1; }
mkdir -p /mnt
# noauto_da_alloc: ext4 by default starts writeback of a file that is
# renamed over another one (the "auto_da_alloc" heuristic for applications
# that forget fsync), which would hide a missing fsync of the temp file.
# Other file systems (XFS, btrfs in some modes, f2fs) and ext4 mounted so
# have no such heuristic: the test must see what the code guarantees alone.
mount -t ext4 -o noauto_da_alloc /dev/vda /mnt || { echo "PC_FAIL: mount /dev/vda"; exit 1; }
echo "PC: mounted at $(cut -d' ' -f1 /proc/uptime) s"

CFG=/tmp/powercut.toml
cat > "$CFG" <<TOML
[paths]
state_dir = "/mnt/state"
checkpoint_period_s = 0.25
[sim]
pacing = 1
duration_s = 1e7
TOML

if [ -e /mnt/state ]; then
  qfusiond --check-checkpoint /mnt/state/checkpoint --config "$CFG" > /tmp/check.txt 2>&1
  rc=$?
  sed 's/^/PC_CHECK /' /tmp/check.txt
  echo "PC_CHECK_RC $rc"
  echo "PC_FILES $(ls /mnt/state | tr '\n' ' ')"
fi

# Slowed writer (test only): 3 x 40 ms of every write spent between its
# steps, so the cuts land in each of them (write -> fsync -> rename -> fsync
# of the directory) as well as between writes.
export QFUSION_TEST_CHECKPOINT_TRACE=1 QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS=40
if [ "$(arg last)" != 1 ]; then
  qfusiond --config "$CFG" --print none > /dev/null
  echo "PC_FAIL: qfusiond exited with $? before the power cut"
  exit 1
fi
# The last boot: once the start-up line is out, a clean stop (which writes
# a final checkpoint), its log to the console, and a clean unmount.
qfusiond --config "$CFG" --print none > /dev/null 2> /tmp/qfusiond.err &
QF=$!
started() { grep -qE "resumed from checkpoint|no checkpoint at|checkpoint refused" /tmp/qfusiond.err; }
wait_for started || echo "PC_FAIL: no start-up line"
kill -TERM $QF
wait $QF
rc=$?
cat /tmp/qfusiond.err
echo "PC_STOP_RC $rc"
umount /mnt || { echo "PC_FAIL: umount"; exit 1; }
[ $rc -eq 0 ]
