#!/bin/sh
# Cross-build cmocka for 32-bit big-endian PowerPC from Debian's own source package.
#
#   scripts/cross/cmocka_ppc.sh [BUILD_DIR]     (default build)
#
# Result: BUILD_DIR/ppc/cmocka/include/cmocka.h and BUILD_DIR/ppc/cmocka/lib/libcmocka.a
# (static, powerpc-linux-gnu-gcc). The sources are fetched with `apt-get source cmocka` into
# BUILD_DIR/ppc/src/ at build time and never committed. If apt has no deb-src entry, one is
# added for the configured Debian mirror (needs root; otherwise this stops and says how).
# Idempotent: does nothing when the library exists.
set -eu

build=${1:-build}
out="$build/ppc"
prefix="$(pwd)/$out/cmocka"
if [ -f "$prefix/lib/libcmocka.a" ] && [ -f "$prefix/include/cmocka.h" ]; then
    exit 0
fi
for tool in powerpc-linux-gnu-gcc cmake apt-get dpkg-source; do
    if ! command -v "$tool" >/dev/null 2>&1; then
        echo "cmocka_ppc: $tool not found (Debian: gcc-powerpc-linux-gnu cmake dpkg-dev)" >&2
        exit 1
    fi
done

if ! apt-get source --print-uris cmocka >/dev/null 2>&1; then
    if [ "$(id -u)" != 0 ]; then
        echo "cmocka_ppc: apt has no deb-src entry; as root add one, e.g. a copy of" >&2
        echo "  /etc/apt/sources.list.d/debian.sources with 'Types: deb-src', then apt-get update" >&2
        exit 1
    fi
    src=/etc/apt/sources.list.d/debian.sources
    dst=/etc/apt/sources.list.d/debian-src.sources
    if [ -f "$src" ]; then
        sed 's/^Types: deb$/Types: deb-src/' "$src" > "$dst"
    else
        printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: bookworm\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' > "$dst"
    fi
    echo "cmocka_ppc: added $dst" >&2
    apt-get update -qq
fi

mkdir -p "$out/src"
(
    cd "$out/src"
    if ! ls -d cmocka-*/ >/dev/null 2>&1; then
        apt-get source -qq cmocka
    fi
)
srcdir=$(ls -d "$out"/src/cmocka-*/ | head -n 1)
cmake -S "$srcdir" -B "$out/cmocka-build" \
    -DCMAKE_SYSTEM_NAME=Linux -DCMAKE_SYSTEM_PROCESSOR=powerpc \
    -DCMAKE_C_COMPILER=powerpc-linux-gnu-gcc -DCMAKE_BUILD_TYPE=Release \
    -DWITH_STATIC_LIB=ON -DWITH_EXAMPLES=OFF -DUNIT_TESTING=OFF \
    -DCMAKE_INSTALL_PREFIX="$prefix" >"$out/cmocka-build.log" 2>&1 ||
    { tail -n 30 "$out/cmocka-build.log" >&2; exit 1; }
cmake --build "$out/cmocka-build" -j 2 >>"$out/cmocka-build.log" 2>&1 ||
    { tail -n 30 "$out/cmocka-build.log" >&2; exit 1; }
mkdir -p "$prefix/include" "$prefix/lib"
cp "$srcdir/include/cmocka.h" "$prefix/include/"
lib=$(find "$out/cmocka-build" -name 'libcmocka*.a' | head -n 1)
if [ -z "$lib" ]; then
    echo "cmocka_ppc: no static library was built (see $out/cmocka-build.log)" >&2
    exit 1
fi
cp "$lib" "$prefix/lib/libcmocka.a"
echo "cmocka_ppc: $prefix/lib/libcmocka.a" >&2
