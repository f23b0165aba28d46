# Sourced by scripts/hil/run.sh and scripts/hil/powercut.sh: the one QEMU
# command line of the HIL guest (bash).
#
# hil_qemu_cmd ENTRY INITRAMFS APPEND [EXTRA_QEMU_ARG...]
#   sets the array HIL_QEMU to the qemu-system-x86_64 command booting the
#   prepared kernel of ENTRY (scripts/hil/prepare.sh; the ELF vmlinux via
#   PVH when there is one, else the bzImage) with INITRAMFS, the serial
#   console on stdout, no network, no reboot, and isa-debug-exit at 0xf4
#   (qemu's status = (code << 1) | 1). HIL_ACCEL picks the accelerator
#   (default tcg); HIL_ICOUNT, if set and not "off", QEMU's -icount
#   (scripts/hil/run.sh sets it).
hil_qemu_cmd() {
  local entry=$1 initrd=$2 append=$3 kernel
  shift 3
  kernel=$entry/vmlinux
  [[ -e "$kernel" ]] || kernel=$entry/vmlinuz
  local icount=()
  [[ -n "${HIL_ICOUNT:-}" && "$HIL_ICOUNT" != off && "${HIL_ACCEL:-tcg}" == tcg ]] && icount=(-icount "$HIL_ICOUNT")
  HIL_QEMU=(qemu-system-x86_64 -accel "${HIL_ACCEL:-tcg}" "${icount[@]}" -m 512 -smp 1 -nographic -no-reboot -nic none
            -kernel "$kernel" -initrd "$initrd"
            -append "console=ttyS0 quiet panic=-1 $append"
            -device isa-debug-exit,iobase=0xf4,iosize=0x04 "$@")
}
