#!/usr/bin/env bash
# ThreadSanitizer (nightly, std rebuilt with the sanitizer; about 15 minutes on 2 cores; not in
# CI) over
#   1. the replan service's and the live world's tests (worker threads, supersede, cancel,
#      handover, updates while planning), and
#   2. the C stress tests (tests/c/test_stress.c: 4 threads on one planner and scene;
#      tests/c/test_live_stress.c: updates, obstacles and two live planners at once) against the
#      library built with the sanitizer, linked into clang -fsanitize=thread programs.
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
CARGO_TARGET_DIR="$TT" cargo +nightly test -Zbuild-std --target x86_64-unknown-linux-gnu \
    -p dragonpath --lib --no-default-features --features bake -- runtime:: live:: 2>&1 | tee "$T/tsan.log"
check "$T/tsan.log"
CARGO_TARGET_DIR="$TT" cargo +nightly build -Zbuild-std --target x86_64-unknown-linux-gnu \
    -p dragonpath --lib --release --no-default-features --features bake
lib="$TT/x86_64-unknown-linux-gnu/release"
CF=(-std=c11 -D_POSIX_C_SOURCE=200809L -g -O1 -fsanitize=thread -DDRAGONPATH_BAKE -DDRAGONPATH_LIVE
    -Iinclude -Itests/c)
clang "${CF[@]}" tests/c/test_stress.c -L"$lib" -ldragonpath -lpthread -lm -o "$TT/test_stress"
clang "${CF[@]}" tests/c/test_live_stress.c -L"$lib" -ldragonpath -lpthread -lm -o "$TT/test_live_stress"
DP_STRESS_SECONDS=10 LD_LIBRARY_PATH="$lib" "$TT/test_stress" 2>&1 | tee "$T/tsan-c.log"
DP_LIVE_STRESS_UPDATES=1000 LD_LIBRARY_PATH="$lib" "$TT/test_live_stress" 2>&1 | tee -a "$T/tsan-c.log"
check "$T/tsan-c.log"
echo "ThreadSanitizer: no race reported"
