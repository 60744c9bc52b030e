#!/usr/bin/env bash
# Fetch Debian's stock amd64 kernel (bookworm, linux-image-6.1.0-*-amd64) for the HIL VM.
#
# The development machines run a kernel without CAN; the HIL harness boots this kernel under
# qemu (TCG) because it ships vcan, can-raw and 9p as modules. The package is only
# downloaded (`apt-get download`) and unpacked (`dpkg-deb -x`), never installed.
# The "-cloud-amd64" flavour has neither vcan nor 9p and must not be used.
#
# Result: .cache/vm/kernel/ (the unpacked package) and .cache/vm/kernel.env with
#   VM_KVER=<version>  VM_VMLINUZ=<path>  VM_MODDIR=<path to lib/modules/<version>>
# Idempotent: returns at once when kernel.env exists and its files are present.
# Override the package with VM_KERNEL_PKG=linux-image-6.1.0-NN-amd64.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cache="$root/.cache/vm"
envfile="$cache/kernel.env"

if [[ -f $envfile ]]; then
    # shellcheck disable=SC1090
    source "$envfile"
    if [[ -f ${VM_VMLINUZ:-} && -d ${VM_MODDIR:-} ]]; then
        exit 0
    fi
fi

pkg="${VM_KERNEL_PKG:-}"
if [[ -z $pkg ]]; then
    # The metapackage names the current ABI, e.g. linux-image-6.1.0-58-amd64.
    pkg=$(apt-cache depends linux-image-amd64 2>/dev/null |
        sed -n 's/^ *Depends: \(linux-image-[0-9.]*-[0-9]*-amd64\)$/\1/p' | head -n1)
fi
if [[ -z $pkg ]]; then
    pkg=$(apt-cache search --names-only '^linux-image-6\.1\.0-[0-9]+-amd64$' 2>/dev/null |
        awk '{print $1}' | sort -V | tail -n1)
fi
if [[ -z $pkg || $pkg == *cloud* ]]; then
    echo "fetch_kernel: cannot find a linux-image-6.1.0-*-amd64 package (apt-get update?)" >&2
    exit 1
fi

mkdir -p "$cache/debs"
echo "fetch_kernel: downloading $pkg (~70 MB, once)"
(cd "$cache/debs" && apt-get download -q "$pkg")
deb=$(ls -t "$cache/debs/${pkg}"_*.deb | head -n1)
rm -rf "$cache/kernel.tmp"
dpkg-deb -x "$deb" "$cache/kernel.tmp"
rm -rf "$cache/kernel"
mv "$cache/kernel.tmp" "$cache/kernel"
rm -f "$deb"

kver=$(ls "$cache/kernel/lib/modules" | head -n1)
vmlinuz="$cache/kernel/boot/vmlinuz-$kver"
moddir="$cache/kernel/lib/modules/$kver"
for f in "$moddir/kernel/drivers/net/can/vcan.ko" "$moddir/kernel/fs/9p/9p.ko"; do
    [[ -f $f ]] || { echo "fetch_kernel: $pkg lacks $f (wrong flavour?)" >&2; exit 1; }
done
[[ -f $vmlinuz ]] || { echo "fetch_kernel: no $vmlinuz in $pkg" >&2; exit 1; }
printf 'VM_KVER=%s\nVM_VMLINUZ=%s\nVM_MODDIR=%s\n' "$kver" "$vmlinuz" "$moddir" >"$envfile.tmp"
mv "$envfile.tmp" "$envfile"
echo "fetch_kernel: kernel $kver ready in $cache/kernel"
