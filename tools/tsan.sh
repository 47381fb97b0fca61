#!/usr/bin/env bash
# ThreadSanitizer (nightly, std rebuilt with the sanitizer; about 15 minutes on 2 cores; not in
# CI), in release builds, over
#   1. the C stress tests (tests/c/test_stress.c: 4 threads on one planner and scene;
#      tests/c/test_live_stress.c: updates, obstacles and two live planners at once) against the
#      library built with the sanitizer, linked into clang -fsanitize=thread programs, and
#   2. the replan service's tests (worker threads, supersede, cancel, handover), the streaming
#      scene's (its loading thread, snapshots taken while it publishes, planners on it; all under
#      `runtime::`) and the live world's threaded test (updates while four threads plan).
# Any data race fails with a "WARNING: ThreadSanitizer" report; logs in target/tsan*.log.
set -euo pipefail
cd "$(dirname "$0")/.."
rustup +nightly component add rust-src >/dev/null 2>&1 || true
T="${CARGO_TARGET_DIR:-target}"
TT="$T/tsan"
mkdir -p "$TT"
export RUSTFLAGS="-Zsanitizer=thread"
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
check() {
    if grep -q "WARNING: ThreadSanitizer" "$1"; then
        echo "ThreadSanitizer reported a race: see $1" >&2
        exit 1
    fi
}
CARGO_TARGET_DIR="$TT" cargo +nightly build -Zbuild-std --target x86_64-unknown-linux-gnu \
    -p dragonpath --lib --release --no-default-features --features bake
lib="$TT/x86_64-unknown-linux-gnu/release"
CF=(-std=c11 -D_POSIX_C_SOURCE=200809L -g -O1 -fsanitize=thread -DDRAGONPATH_BAKE -DDRAGONPATH_LIVE
    -Iinclude -Itests/c)
# The library's instrumentation comes from rustc's LLVM, newer than Debian clang's TSan runtime
# (it calls __tsan_memcpy and friends): the programs link rustc's own TSan runtime instead, and
# export it (-rdynamic) for the library to bind to.
rt="$(rustc +nightly --print sysroot)/lib/rustlib/x86_64-unknown-linux-gnu/lib/librustc-nightly_rt.tsan.a"
for t in test_stress test_live_stress; do
    clang "${CF[@]}" -c "tests/c/$t.c" -o "$TT/$t.o"
    clang "$TT/$t.o" -Wl,--whole-archive "$rt" -Wl,--no-whole-archive -rdynamic \
        -L"$lib" -ldragonpath -lpthread -lm -ldl -lrt -o "$TT/$t"
done
DP_STRESS_SECONDS=10 LD_LIBRARY_PATH="$lib" "$TT/test_stress" 2>&1 | tee "$T/tsan-c.log"
DP_LIVE_STRESS_UPDATES=1000 LD_LIBRARY_PATH="$lib" "$TT/test_live_stress" 2>&1 | tee -a "$T/tsan-c.log"
check "$T/tsan-c.log"
# Release (unoptimised, the tests that bake scenes take far too long under the sanitizer); of
# the live world's tests the one with threads: updates interleaved with replans on four threads
# (300 updates: its default 10,000 take an hour under the sanitizer).
DP_LIVE_STRESS_UPDATES=300 CARGO_TARGET_DIR="$TT" cargo +nightly test -Zbuild-std --target x86_64-unknown-linux-gnu --release \
    -p dragonpath --lib --no-default-features --features bake -- runtime:: live::tests::updates_interleaved 2>&1 | tee "$T/tsan.log"
check "$T/tsan.log"
echo "ThreadSanitizer: no race reported"
