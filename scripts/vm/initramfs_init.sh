#!/bin/busybox sh
# /init of the HIL VM's initramfs (stage 1). Runs as PID 1 with only busybox.
# Loads the virtio/9p and CAN modules, mounts the host's / (read-only 9p, tag hostroot) and
# the project folder (writable 9p, tag project) at its host path, then switch_root into the
# host root and hands over to the project's stage 2 (scripts/vm/guest_stage2.sh).
/bin/busybox mkdir -p /proc /sys /dev /newroot
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t sysfs sysfs /sys
/bin/busybox mount -t devtmpfs devtmpfs /dev

fail() {
    echo "hil-vm stage1: $*" >/dev/console
    /bin/busybox poweroff -f
}

# Some modules depend on others: two passes load every one of them whatever the order.
for pass in 1 2; do
    for m in virtio virtio_ring virtio_pci_legacy_dev virtio_pci_modern_dev virtio_pci \
        netfs fscache 9pnet 9pnet_virtio 9p can can-raw can-dev vcan; do
        grep -q "^$(echo "$m" | tr - _) " /proc/modules && continue
        /bin/busybox insmod "/modules/$m.ko" 2>/dev/null
    done
done
for m in 9p can_raw vcan; do
    grep -q "^$m " /proc/modules || fail "module $m did not load"
done

root=""
for arg in $(cat /proc/cmdline); do
    case "$arg" in
        hil_root=*) root="${arg#hil_root=}" ;;
    esac
done
[ -n "$root" ] || fail "no hil_root= on the kernel command line"

opts=trans=virtio,version=9p2000.L,msize=512000
/bin/busybox mount -t 9p -o "$opts,ro,cache=loose" hostroot /newroot || fail "cannot mount hostroot"
# The venv is only read: serve it from the cached read-only view (Python imports over an
# uncached 9p mount cost seconds each); everything else of the project is live and writable.
/bin/busybox mount -t tmpfs -o mode=0755 tmpfs /newroot/run || fail "cannot mount /run"
/bin/busybox mkdir -p /newroot/run/hil-ro
/bin/busybox mount --bind "/newroot$root" /newroot/run/hil-ro || fail "cannot bind project"
/bin/busybox mount -t 9p -o "$opts,cache=none" project "/newroot$root" || fail "cannot mount project"
if [ -d "/newroot$root/.venv" ]; then
    /bin/busybox mount --bind "/newroot/run/hil-ro/.venv" "/newroot$root/.venv" ||
        fail "cannot bind the venv"
fi
/bin/busybox mount --move /proc /newroot/proc
/bin/busybox mount --move /sys /newroot/sys
/bin/busybox mount --move /dev /newroot/dev
exec /bin/busybox switch_root /newroot /bin/sh "$root/scripts/vm/guest_stage2.sh"
