#!/usr/bin/env bash
# scripts/hil/mkinitramfs.sh ENTRY OUT.cpio [--bin FILE]... [--test FILE]... [--data FILE]...
#
# Packs the HIL initramfs:
#   /init                     tests/hil/init (PID 1)
#   /bin/*                    busybox-static and its applets
#   /usr/bin/*                can-utils (candump, cansend, cangen), libgpiod tools,
#                             and every --bin FILE (qfusiond, qfusion-sim-feed,
#                             qfusion-replay, probes, the LD_PRELOAD allocation
#                             counter .so), each with the shared
#                             libraries ldd reports and the dynamic loader
#   /hil-tests/NAME           every --test FILE (run in name order by /init)
#   /hil-data/NAME            every --data FILE (configs, expected values)
#   /lib/modules/<KV>/...     the prepared modules (scripts/hil/prepare.sh)
# ENTRY is the directory prepare.sh printed. No root needed (cpio -R 0:0).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
ENTRY=$(cd "${1:?usage: mkinitramfs.sh ENTRY OUT [--bin F]... [--test F]... [--data F]...}" && pwd)
OUT=${2:?output path}
shift 2
KV=$(cat "$ENTRY/kversion")
ST=$(mktemp -d)
trap 'rm -rf "$ST"' EXIT
mkdir -p "$ST"/{bin,sbin,usr/bin,usr/sbin,lib/x86_64-linux-gnu,lib64,proc,sys,dev,tmp,run,etc,hil-tests,hil-data,root}

copy_elf() {  # copy_elf SRC DEST: the binary, its shared libraries and the loader
  install -D -m 0755 "$1" "$ST$2"
  local lib
  for lib in $(ldd "$1" 2>/dev/null | grep -o '/[^ )]*'); do
    [[ -e "$ST$lib" ]] || install -D -m 0755 "$(readlink -f "$lib")" "$ST$lib"
  done
}

install -m 0755 /bin/busybox "$ST/bin/busybox"
for a in $("$ST/bin/busybox" --list); do
  [[ -e "$ST/bin/$a" ]] || ln -s busybox "$ST/bin/$a"
done
for b in candump cansend cangen gpiodetect gpioinfo gpioget gpioset gpiomon gpiofind; do
  copy_elf "$(command -v "$b")" "/usr/bin/$b"
done

while [[ $# -gt 0 ]]; do
  case $1 in
    --bin)  copy_elf "$2" "/usr/bin/$(basename "$2")"; shift 2 ;;
    --test) install -D -m 0755 "$2" "$ST/hil-tests/$(basename "$2")"; shift 2 ;;
    --data) install -D -m 0644 "$2" "$ST/hil-data/$(basename "$2")"; shift 2 ;;
    *) echo "mkinitramfs: unknown argument $1" >&2; exit 2 ;;
  esac
done

cp -a "$ENTRY/modules/lib" "$ST/"
install -m 0755 "$ROOT/tests/hil/init" "$ST/init"
echo "root:x:0:0:root:/root:/bin/sh" > "$ST/etc/passwd"
[[ $(id -u) -eq 0 ]] && mknod -m 600 "$ST/dev/console" c 5 1

# Uncompressed: ~0.2 s faster to boot under TCG than gzip.
( cd "$ST" && find . | LC_ALL=C sort | cpio -o -H newc -R 0:0 --quiet ) > "$OUT"
echo "hil/mkinitramfs: $OUT ($(du -k "$OUT" | cut -f1) KiB, kernel $KV)" >&2
