#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 20) with its seed corpus; fails on any crash.
# Long campaigns: tools/fuzz.sh 1800 (corpora grow in target/fuzz-corpus; crashes land in
# fuzz/artifacts/<target>/ — turn each into a regression test named after what it found).
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-20}"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
cargo +nightly fuzz build -O
for t in dpscene regions obj gltf osm osm_geom c_abi live; do
    mkdir -p "target/fuzz-corpus/$t"
    log="target/fuzz-corpus/$t.log"
    if ! cargo +nightly fuzz run -O "$t" "target/fuzz-corpus/$t" "fuzz/corpus/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1; then
        tail -40 "$log"
        echo "fuzz target $t crashed: see fuzz/artifacts/$t" >&2
        exit 1
    fi
    printf 'fuzz %-8s %s\n' "$t" "$(grep -m1 -E '^Done [0-9]+ runs' "$log" || echo 'no summary')"
done
