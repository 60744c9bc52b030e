#!/bin/sh
# Stage 2 of the HIL VM, PID 1 on the host's root file system (read-only 9p).
# Sets up the rig's network (vcan0, vcan1, multicast on lo, large socket buffers), runs the job the
# harness wrote into <project>/<hil_job>/cmd.sh with the project root as working directory,
# writes its exit status to <hil_job>/rc and powers off. Uses only busybox and iproute2:
# the guest has no kmod and no sysctl.
root=""
job=""
for arg in $(cat /proc/cmdline); do
    case "$arg" in
        hil_root=*) root="${arg#hil_root=}" ;;
        hil_job=*) job="${arg#hil_job=}" ;;
    esac
done
jobdir="$root/$job"

bye() {
    sync
    /bin/busybox poweroff -f
}
status() {
    echo "$1" >"$jobdir/rc.tmp" && mv "$jobdir/rc.tmp" "$jobdir/rc"
}
note() {
    echo "hil-vm: $*" >/dev/console
}

# The guest's own /tmp. A project checked out under /tmp would be hidden by it: carry the
# project's mount (with the venv's bind mount below it) over to the new /tmp.
case "$root/" in
/tmp/*)
    mkdir -p /run/hil-project &&
        mount --move "$root" /run/hil-project &&
        mount -t tmpfs -o mode=1777 tmpfs /tmp &&
        mkdir -p "$root" &&
        mount --move /run/hil-project "$root" || {
        note "cannot keep the project $root visible under the guest's /tmp"
        bye
    }
    ;;
*)
    mount -t tmpfs -o mode=1777 tmpfs /tmp
    ;;
esac
mkdir -p /dev/shm /dev/pts
mount -t tmpfs -o mode=1777 tmpfs /dev/shm
mount -t devpts devpts /dev/pts

ip link set lo up || { note "lo up failed"; status 201; bye; }
ip route add 224.0.0.0/4 dev lo || { note "multicast route failed"; status 202; bye; }
# Two buses: two rigs can run side by side (one per vCPU) without seeing each other.
for bus in vcan0 vcan1; do
    ip link add dev $bus type vcan && ip link set $bus up || {
        note "$bus failed"; status 203; bye;
    }
done
# 16 MiB socket buffers: bursts of 1000 CAN frames or LCM messages must not be dropped.
echo 16777216 >/proc/sys/net/core/rmem_max
echo 16777216 >/proc/sys/net/core/wmem_max
echo 1 >"$jobdir/booted"

export HOME=/tmp
export PATH="$root/.venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
export HIL_INSIDE=vm
export HIL_ROOT="$root"
export LANG=C.UTF-8
export PYTHONDONTWRITEBYTECODE=1
# matplotlib's font cache in the project (writable over 9p): built once, not at every boot
export MPLCONFIGDIR="$root/.cache/vm/matplotlib"
mkdir -p "$MPLCONFIGDIR" 2>/dev/null || unset MPLCONFIGDIR
[ -f "$jobdir/env.sh" ] && . "$jobdir/env.sh"
cd "$root" || { status 204; bye; }
sh "$jobdir/cmd.sh" </dev/null >/dev/console 2>&1
status $?
bye
