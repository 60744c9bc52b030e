#!/usr/bin/env bash
# Build the HIL VM's initramfs: static busybox, the stage-1 /init and the virtio, 9p and CAN
# modules of the kernel fetched by fetch_kernel.sh. Output: .cache/vm/initramfs.cpio.gz.
# Rebuilt only when this script, the /init script or the kernel changed.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cache="$root/.cache/vm"
out="$cache/initramfs.cpio.gz"
"$here/fetch_kernel.sh" >&2
# shellcheck disable=SC1091
source "$cache/kernel.env"
if [[ -f $out && $out -nt $here/build_initramfs.sh && $out -nt $here/initramfs_init.sh &&
    $out -nt $cache/kernel.env ]]; then
    exit 0
fi
busybox=$(command -v busybox || true)
if [[ -z $busybox ]] || ! file -L "$busybox" 2>/dev/null | grep -q 'statically linked'; then
    for b in /bin/busybox /usr/bin/busybox; do
        [[ -x $b ]] && busybox=$b && break
    done
fi
[[ -n $busybox ]] || { echo "build_initramfs: busybox-static is not installed" >&2; exit 1; }

tmp=$(mktemp -d "$cache/initramfs.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/bin" "$tmp/modules"
cp "$busybox" "$tmp/bin/busybox"
ln -s busybox "$tmp/bin/sh"
install -m 0755 "$here/initramfs_init.sh" "$tmp/init"
k="$VM_MODDIR/kernel"
for rel in drivers/virtio/virtio.ko drivers/virtio/virtio_ring.ko \
    drivers/virtio/virtio_pci_legacy_dev.ko drivers/virtio/virtio_pci_modern_dev.ko \
    drivers/virtio/virtio_pci.ko fs/netfs/netfs.ko fs/fscache/fscache.ko net/9p/9pnet.ko \
    net/9p/9pnet_virtio.ko fs/9p/9p.ko net/can/can.ko net/can/can-raw.ko \
    drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
    [[ -f $k/$rel ]] || { echo "build_initramfs: missing module $k/$rel" >&2; exit 1; }
    cp "$k/$rel" "$tmp/modules/"
done
(cd "$tmp" && find . | cpio -o -H newc --quiet | gzip -1) >"$out.tmp"
mv "$out.tmp" "$out"
echo "build_initramfs: $out" >&2
