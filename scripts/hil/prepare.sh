#!/usr/bin/env bash
# scripts/hil/prepare.sh [CACHE_ROOT]
#
# Prepares (once) the guest kernel for the HIL tests and caches it, keyed by
# the Debian kernel package version and the layout of the entry (LAYOUT
# below: bumped whenever the entry gains content, so an older entry without
# it is never reused):
#   CACHE_ROOT/<kpkg>_<version>_layout<N>/  (default CACHE_ROOT: $QFUSION_HIL_CACHE,
#                                            else ${XDG_CACHE_HOME:-~/.cache}/qfusion-hil)
#       vmlinux      uncompressed ELF (QEMU boots it via PVH: no in-guest XZ)
#       vmlinuz      the Debian bzImage (fallback)
#       kversion     uname -r of the guest, e.g. 6.1.0-58-amd64
#       kpkgversion  Debian package version
#       modules/     lib/modules/<KV>/ subset: can, can-raw, can-dev, vcan,
#                    configfs + out-of-tree irq-sim-mod, gpio-sim; for the
#                    power-cut test's virtio disk: virtio_ring, virtio,
#                    virtio_pci(_legacy,_modern)_dev, virtio_pci, virtio_blk,
#                    crc16, mbcache, jbd2, crc32c_generic, ext4 (+ modules.dep)
#       READY        written last; its presence means the entry is complete
# Prints the entry's path on stdout (logs go to stderr).
#
# Only `apt-get download` is used: the kernel packages are unpacked with
# dpkg -x into a scratch dir and NEVER installed. Debian 12's amd64 kernels
# have CONFIG_GPIO_SIM / CONFIG_IRQ_SIM unset, so gpio-sim.c and irq_sim.c are
# built out of tree against linux-headers + linux-source of the very same
# version (gpio-sim uses the gpiolib-internal gpiolib.h, whose struct layouts
# must match the running kernel). irq_sim.c calls irq_to_desc(), which is not
# exported to modules: it is patched to generic_handle_irq(), the same dispatch.
#
# Host packages (scripts/bootstrap.sh installs them): gcc-12 make libelf1 kmod
# xz-utils (module build, depmod), apt-get/dpkg (download, unpack).
set -euo pipefail

log() { echo "hil/prepare: $*" >&2; }

ROOT=${1:-${QFUSION_HIL_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/qfusion-hil}}
mkdir -p "$ROOT"
ROOT=$(cd "$ROOT" && pwd)

# Which ABI does the meta package point at? (bookworm: linux-image-6.1.0-NN-amd64)
KPKG=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
if [[ -z "$KPKG" ]]; then
  # A stale apt list can lack the meta package: refresh once (root only).
  if [[ $(id -u) -eq 0 ]]; then apt-get update -q >&2 || true; fi
  KPKG=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
fi
[[ -n "$KPKG" ]] || { log "cannot resolve linux-image-amd64 (apt-get update?)"; exit 1; }
KVER=$(apt-cache policy "$KPKG" | awk '/Candidate:/{print $2; exit}')
KV=${KPKG#linux-image-}                # 6.1.0-58-amd64
ABI=${KV%-amd64}                       # 6.1.0-58
SER=$(echo "$KV" | cut -d. -f1,2)      # 6.1
# 2: + the virtio disk and ext4 modules (scripts/hil/powercut.sh).
LAYOUT=2
KEY="${KPKG}_${KVER}_layout${LAYOUT}"
ENTRY="$ROOT/$KEY"

if [[ -e "$ENTRY/READY" ]]; then
  log "cached: $ENTRY"
  echo "$ENTRY"
  exit 0
fi

t0=$SECONDS
log "preparing guest kernel $KPKG ($KVER) in $ENTRY"
DEBS="$ROOT/debs"                      # shared across entries; safe to delete
mkdir -p "$DEBS"
PKGS=("$KPKG" "linux-headers-$KV" "linux-headers-$ABI-common" "linux-kbuild-$SER" "linux-source-$SER")
need=()
for p in "${PKGS[@]}"; do
  ls "$DEBS/${p}"_*.deb >/dev/null 2>&1 || need+=("$p")
done
if [[ ${#need[@]} -gt 0 ]]; then
  log "apt-get download ${need[*]}"
  ( cd "$DEBS" && apt-get download "${need[@]}" 2>&1 | { grep -v -i unsandboxed || true; } >&2 )
fi
for p in "${PKGS[@]}"; do
  ls "$DEBS/${p}"_*.deb >/dev/null 2>&1 || { log "download of $p failed"; exit 1; }
done

TMP="$ROOT/.tmp-$KEY.$$"
rm -rf "$TMP"
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$TMP/root" "$TMP/out"
for p in "${PKGS[@]}"; do dpkg -x "$(ls "$DEBS/${p}"_*.deb | head -n1)" "$TMP/root"; done
OUT=$TMP/out
cp "$TMP/root/boot/vmlinuz-$KV" "$OUT/vmlinuz"
echo "$KV" > "$OUT/kversion"
echo "$KVER" > "$OUT/kpkgversion"

# Uncompressed ELF vmlinux from the bzImage's XZ payload (the stream has
# trailing data, so xz exits non-zero; the ELF magic is what we check).
pos=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$OUT/vmlinuz" | head -n1 | cut -d: -f1 || true)
if [[ -n "$pos" ]]; then
  tail -c +$((pos + 1)) "$OUT/vmlinuz" | xz -dc > "$OUT/vmlinux" 2>/dev/null || true
fi
if [[ "$(head -c4 "$OUT/vmlinux" 2>/dev/null | od -An -tx1 | tr -d ' ')" != 7f454c46 ]]; then
  log "no ELF vmlinux extracted; will boot the bzImage (slower)"
  rm -f "$OUT/vmlinux"
fi

# Modules the HIL image needs (Debian 12 ships them uncompressed).
MD=$OUT/modules/lib/modules/$KV
SRCMD=$TMP/root/lib/modules/$KV
for m in kernel/net/can/can.ko kernel/net/can/can-raw.ko \
         kernel/drivers/net/can/dev/can-dev.ko kernel/drivers/net/can/vcan.ko \
         kernel/fs/configfs/configfs.ko \
         kernel/drivers/virtio/virtio_ring.ko kernel/drivers/virtio/virtio.ko \
         kernel/drivers/virtio/virtio_pci_legacy_dev.ko kernel/drivers/virtio/virtio_pci_modern_dev.ko \
         kernel/drivers/virtio/virtio_pci.ko kernel/drivers/block/virtio_blk.ko \
         kernel/lib/crc16.ko kernel/fs/mbcache.ko kernel/fs/jbd2/jbd2.ko \
         kernel/crypto/crc32c_generic.ko kernel/fs/ext4/ext4.ko; do
  install -D -m 0644 "$SRCMD/$m" "$MD/$m"
done
cp "$SRCMD"/modules.{order,builtin,builtin.modinfo} "$MD/"

# Headers: the arch Makefile includes the -common tree by absolute /usr/src
# path; point it at the unpacked copy.
HDR=$TMP/root/usr/src/linux-headers-$KV
sed -i "s|/usr/src/linux-headers-$ABI-common|$TMP/root/usr/src/linux-headers-$ABI-common|" "$HDR/Makefile"

# Only the few source files we need from the 140 MB source tarball.
MOD=$TMP/gpiomod
mkdir -p "$MOD" "$TMP/src"
tar -C "$TMP/src" -xJf "$TMP/root/usr/src/linux-source-$SER.tar.xz" --strip-components=1 \
  "linux-source-$SER/drivers/gpio/gpio-sim.c" \
  "linux-source-$SER/drivers/gpio/gpiolib.h" \
  "linux-source-$SER/kernel/irq/irq_sim.c"
cp "$TMP/src/drivers/gpio/gpio-sim.c" "$TMP/src/drivers/gpio/gpiolib.h" \
   "$TMP/src/kernel/irq/irq_sim.c" "$MOD/"
sed -i 's/handle_simple_irq(irq_to_desc(irqnum));/generic_handle_irq(irqnum);/' "$MOD/irq_sim.c"
grep -q 'generic_handle_irq(irqnum);' "$MOD/irq_sim.c" || { log "irq_sim.c patch did not apply"; exit 1; }
cat > "$MOD/irq-sim-mod.c" <<'CEOF'
/* kernel/irq/irq_sim.c as a module (Debian 12 amd64 has CONFIG_IRQ_SIM unset). */
#include "irq_sim.c"
#include <linux/module.h>
MODULE_LICENSE("GPL");
MODULE_DESCRIPTION("irq_sim, out-of-tree build for the qfusion HIL tests");
CEOF
echo 'obj-m += irq-sim-mod.o gpio-sim.o' > "$MOD/Kbuild"
log "building irq-sim-mod.ko gpio-sim.ko against $KV headers"
make -s -C "$HDR" M="$MOD" -j"$(nproc)" modules 2>&1 | { grep -v 'Skipping BTF' || true; } >&2
mkdir -p "$MD/extra"
for m in irq-sim-mod gpio-sim; do
  strip --strip-debug -o "$MD/extra/$m.ko" "$MOD/$m.ko"
done
depmod -b "$OUT/modules" "$KV"

rm -rf "$ENTRY"
mv "$OUT" "$ENTRY"
date -u +%FT%TZ > "$ENTRY/READY"
log "prepared $ENTRY in $((SECONDS - t0)) s ($(du -sh "$ENTRY" | cut -f1))"
echo "$ENTRY"
