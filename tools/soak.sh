#!/usr/bin/env bash
# One-hour soak (not in CI): a 60 Hz engine loop of replan requests, polls, takes and frees
# against a walking user, with pedestrians moving and spatial-map updates (tests/c/soak.c).
# Prints resident memory, descriptors and threads every minute and fails if they grew.
#   tools/soak.sh [SECONDS]   (default 3600); the log is in target/soak.log
set -euo pipefail
cd "$(dirname "$0")/.."
T="${CARGO_TARGET_DIR:-target}"
secs="${1:-3600}"
cargo build -p dragonpath --release --lib
# The run uses copies, so rebuilding the library meanwhile cannot pull it from under the soak.
dir="$T/soak"
mkdir -p "$dir"
cp "$T/release/libdragonpath.so" "$dir/"
gcc -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -Wall -Wextra -Werror -DDRAGONPATH_BAKE -DDRAGONPATH_LIVE \
    -Iinclude -Itests/c tests/c/soak.c -L"$dir" -ldragonpath -lm -o "$dir/soak"
DP_SOAK_SECONDS="$secs" LD_LIBRARY_PATH="$dir" "$dir/soak" | tee "$T/soak.log"
