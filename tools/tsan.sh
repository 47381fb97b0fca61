#!/usr/bin/env bash
# ThreadSanitizer over the replan service's tests (the worker threads, supersede, cancel,
# handover): nightly, std rebuilt with the sanitizer (about 5 minutes on 2 cores; not in CI).
# Any data race makes the tests fail with a "WARNING: ThreadSanitizer" report.
set -euo pipefail
cd "$(dirname "$0")/.."
rustup +nightly component add rust-src >/dev/null 2>&1 || true
log="${CARGO_TARGET_DIR:-target}/tsan.log"
mkdir -p "$(dirname "$log")"
RUSTFLAGS="-Zsanitizer=thread" CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}/tsan" \
    cargo +nightly test -Zbuild-std --target x86_64-unknown-linux-gnu -p dragonpath --lib \
    --no-default-features --features bake runtime:: 2>&1 | tee "$log"
if grep -q "WARNING: ThreadSanitizer" "$log"; then
    echo "ThreadSanitizer reported a race: see $log" >&2
    exit 1
fi
