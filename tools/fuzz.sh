#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 20) with its seed corpus; fails on any crash.
# Long campaigns: tools/fuzz.sh 1800 (corpora grow in target/fuzz-corpus; crashes land in
# fuzz/artifacts/<target>/ — turn each into a regression test named after what it found).
# FUZZ_JOBS=N runs N targets at once (one core each; default 1), so the eight 30-minute
# campaigns take four hours on one core or two on two.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-20}"
jobs="${FUZZ_JOBS:-1}"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
cargo +nightly fuzz build -O
# The targets run from the binaries built once here (not through `cargo fuzz run`, which would
# rebuild each from the sources as they are when its turn comes).
# cargo fuzz builds under CARGO_TARGET_DIR when it is set, else under fuzz/target.
host="$(rustc -vV | sed -n 's/^host: //p')"
bin="fuzz/target/$host/release"
for d in "${CARGO_TARGET_DIR:-}" "fuzz/${CARGO_TARGET_DIR:-}"; do
    if [ -n "${CARGO_TARGET_DIR:-}" ] && [ -x "$d/$host/release/dpscene" ]; then bin="$d/$host/release"; break; fi
done

run_target() {
    local t="$1" log="target/fuzz-corpus/$1.log"
    mkdir -p "target/fuzz-corpus/$t" "fuzz/artifacts/$t"
    if ! "$bin/$t" -artifact_prefix="fuzz/artifacts/$t/" -max_total_time="$secs" -rss_limit_mb=2048 \
        -print_final_stats=1 "target/fuzz-corpus/$t" "fuzz/corpus/$t" >"$log" 2>&1; then
        tail -40 "$log"
        echo "fuzz target $t crashed: see fuzz/artifacts/$t" >&2
        return 1
    fi
    printf 'fuzz %-8s %s; coverage %s\n' "$t" \
        "$(grep -m1 -E '^Done [0-9]+ runs' "$log" || echo 'no summary')" \
        "$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | cut -d' ' -f2)"
}

failed=0
running=0
for t in dpscene regions obj gltf osm osm_geom c_abi live; do
    if [ "$jobs" -le 1 ]; then
        run_target "$t" || exit 1
        continue
    fi
    if [ "$running" -ge "$jobs" ]; then
        wait -n || failed=1
        running=$((running - 1))
    fi
    run_target "$t" &
    running=$((running + 1))
done
while [ "$running" -gt 0 ]; do
    wait -n || failed=1
    running=$((running - 1))
done
exit "$failed"
