#!/usr/bin/env bash
# Installs everything the build and the tests need; safe to run again.
#   1. Debian packages (as root: apt-get install; otherwise: print the sudo line, stop).
#   2. The Python venv in .venv from the pinned requirements.txt plus host_tools (editable).
#   3. The VM kernel for HIL tests on kernels without CAN (scripts/vm/fetch_kernel.sh).
#   4. Unity, the C test framework, from Debian's cjson source package into
#      build/third_party/unity (scripts/third_party/fetch_unity.sh).
# Fast when everything is present: one dpkg-query call and two stamp checks.
set -euo pipefail
cd "$(dirname "$0")/.."

deb_packages=(
    gcc make libc6-dev python3 python3-venv
    clang-format cppcheck valgrind
    can-utils iproute2
    qemu-system-x86 busybox-static cpio
    gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm # Cortex-M4F tests (mps2-an386)
    gcc-powerpc-linux-gnu libc6-dev-powerpc-cross qemu-user
    dpkg-dev # apt-get source (Unity from the cjson source package)
    default-jdk-headless # javac/jar: Java LCM types for lcm-spy (lcm_types/module.mk)
    clang-14 libclang-rt-14-dev # libFuzzer + ASan/UBSan fuzz targets (tests/module.mk)
)

missing_packages() {
    local status
    status=$(dpkg-query -W -f='${Package} ${db:Status-Status}\n' "${deb_packages[@]}" 2>/dev/null || true)
    for pkg in "${deb_packages[@]}"; do
        grep -q "^${pkg} installed$" <<<"$status" || echo "$pkg"
    done
}

mapfile -t missing < <(missing_packages)
if ((${#missing[@]} > 0)); then
    if [[ $(id -u) -eq 0 ]]; then
        echo "bootstrap: installing Debian packages: ${missing[*]}"
        apt-get update -q
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
    else
        echo "bootstrap: missing Debian packages. Run:" >&2
        echo "  sudo apt-get install -y --no-install-recommends ${missing[*]}" >&2
        exit 1
    fi
fi

venv_stamp=.venv/.bootstrap-stamp
if [[ ! -f $venv_stamp || requirements.txt -nt $venv_stamp || host_tools/pyproject.toml -nt $venv_stamp ]]; then
    echo "bootstrap: creating .venv from requirements.txt"
    [[ -x .venv/bin/python ]] || python3 -m venv .venv
    .venv/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt
    if [[ -f host_tools/pyproject.toml ]]; then
        .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e host_tools
    fi
    touch "$venv_stamp"
fi

# The checkout's generated LCM Python types (build/gen/python/rig, written by make) on the
# venv's import path, as an installed rig-host carries them: nothing edits sys.path.
purelib=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$PWD/build/gen/python" >"$purelib/rig_lcm_types.pth"

if [[ -x scripts/vm/fetch_kernel.sh ]]; then
    scripts/vm/fetch_kernel.sh
fi

scripts/third_party/fetch_unity.sh build/third_party/unity

# Everything is in place: the stamp is make's sign of that, newer than this script too.
touch "$venv_stamp"
