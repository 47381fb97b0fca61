#!/usr/bin/env bash
# Windows, tested for real: the plugin cross-built for x86_64-pc-windows-gnu (the run-only
# configuration a headset ships: --no-default-features --features live, the run half plus
# live worlds from the headset's own spatial map), its import table checked (static CRT:
# no vcruntime140.dll, no debug CRT, no libgcc_s / libwinpthread DLLs), and the C API tests and
# the 4-thread stress test built with MinGW and run under Wine.
#
#   tools/windows_tests.sh TARGET_DIR     (./test.sh calls it after installing MinGW and Wine;
#                                          needs TARGET_DIR/release/libdragonpath.so, the host
#                                          build, to bake the tests' scene)
set -euo pipefail
cd "$(dirname "$0")/.."
T="$(realpath -m "${1:-target}")"
W="$T/x86_64-pc-windows-gnu/release"
OUT="$T/windows"
mkdir -p "$OUT"

echo "-- build: cargo build -p dragonpath --release --lib --no-default-features --features live --target x86_64-pc-windows-gnu"
cargo build -p dragonpath --release --lib --no-default-features --features live --target x86_64-pc-windows-gnu

echo "-- import table of dragonpath.dll (objdump -p)"
imports="$(x86_64-w64-mingw32-objdump -p "$W/dragonpath.dll" | sed -n 's/^\s*DLL Name: //p' | sort -fu)"
printf '   %s\n' $imports
# The MSVC runtime (release or debug), the UCRT forwarders, and MinGW's runtime DLLs: none of
# them is on a HoloLens 2 or beside a Unity player, so the DLL must not need them.
bad="$(grep -Ei '^(vcruntime|msvcp|ucrtbase|api-ms-win-crt-|libgcc_s|libwinpthread|libstdc\+\+|concrt|vccorlib)|^msvcr[0-9]+d?\.dll$|d\.dll$' <<<"$imports" | grep -vix 'msvcrt.dll' || true)"
if [ -n "$bad" ]; then
    echo "dragonpath.dll needs C runtime DLLs a device may not have (link the CRT statically, .cargo/config.toml):"
    echo "$bad"
    exit 1
fi
grep -qix 'kernel32.dll' <<<"$imports" # the table was read at all

echo "-- the test harness fails when it should (tests/c/windows/mini_cmocka.h)"
gcc -std=c11 -Wall -Wextra -Wpedantic -Werror -Itests/c tests/c/windows/mini_cmocka_selftest.c -o "$OUT/mini_cmocka_selftest"
"$OUT/mini_cmocka_selftest" >/dev/null 2>&1 && rc=0 || rc=$?
if [ "$rc" != 2 ]; then echo "mini_cmocka: 2 failing tests gave exit status $rc"; exit 1; fi

echo "-- MinGW builds of the C tests, -Wall -Wextra -Wpedantic -Werror (DRAGONPATH_LIVE; no BAKE/ONNX)"
WCFLAGS=(-std=c11 -Wall -Wextra -Wpedantic -Werror -g -DDP_MINI_CMOCKA -DDRAGONPATH_LIVE -Iinclude -Itests/c)
# -static: the test executables carry their own MinGW runtime and winpthread; only the plugin
# is a DLL, linked through its import library.
x86_64-w64-mingw32-gcc "${WCFLAGS[@]}" tests/c/test_api.c "$W/libdragonpath.dll.a" -static -o "$OUT/test_api.exe"
x86_64-w64-mingw32-gcc "${WCFLAGS[@]}" tests/c/test_stress.c "$W/libdragonpath.dll.a" -static -pthread -o "$OUT/test_stress.exe"
x86_64-w64-mingw32-gcc "${WCFLAGS[@]}" tests/c/test_live_stress.c "$W/libdragonpath.dll.a" -static -pthread -o "$OUT/test_live_stress.exe"
x86_64-w64-mingw32-gcc -std=c11 -Wall -Wextra -Werror -O2 -shared tests/c/windows/bcryptprimitives.c -ladvapi32 \
    -o "$OUT/bcryptprimitives.dll"
cp "$W/dragonpath.dll" "$OUT/"

echo "-- the tests' scene, baked by the host library (a run-only build cannot bake)"
gcc -std=c11 -D_POSIX_C_SOURCE=200809L -Wall -Wextra -Wpedantic -Werror -DDRAGONPATH_BAKE -Iinclude -Itests/c \
    tests/c/windows/bake_fixture.c -L"$T/release" -ldragonpath -lm -o "$OUT/bake_fixture"
LD_LIBRARY_PATH="$T/release" "$OUT/bake_fixture" "$OUT/c-test.dpscene"

echo "-- under Wine"
WINE="$(dpkg -L wine64 | grep -m1 '/wine64$')"
export WINEPREFIX="$T/wine-prefix" WINEDEBUG=-all WINEDLLOVERRIDES="mscoree,mshtml="
unset DISPLAY WAYLAND_DISPLAY
if [ ! -f "$WINEPREFIX/system.reg" ]; then
    "$WINE" wineboot --init >/dev/null 2>&1
    "$WINE" winecfg -v win10 >/dev/null 2>&1 # Rust's std targets Windows 10+ (HoloLens 2 is 10/11)
fi
"$WINE" cmd /c ver | tr -d '\r' | grep -v '^$'
export DP_TEST_SCENE="Z:${OUT//\//\\}\\c-test.dpscene"
cd "$OUT"
"$WINE" ./test_api.exe
DP_STRESS_SECONDS=3 "$WINE" ./test_stress.exe
DP_LIVE_STRESS_UPDATES=2000 "$WINE" ./test_live_stress.exe
