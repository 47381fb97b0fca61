#!/usr/bin/env bash
# Runs the README's two commands the way a new user would: from a fresh clone of the committed
# HEAD, with a Python that has no third-party packages (a bare venv first on PATH,
# PYTHONNOUSERSITE=1), no DRAGONPATH_*/ORT_* variables, and a fresh CARGO_TARGET_DIR. CI cannot
# show this: its machine may already hold what a step forgot to install.
#   tools/fresh-check.sh [WORKDIR]   (default: a new directory under /tmp; kept for inspection)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-$(mktemp -d /tmp/dragonpath-fresh.XXXXXX)}"
mkdir -p "$work"
clone="$work/dragonpath"
rm -rf "$clone" "$work/bare-python"
git clone --quiet --no-hardlinks "$repo" "$clone"
python3 -m venv "$work/bare-python"

# Only the toolchain, the system and the bare Python: nothing the developer's shell added.
env_fresh=(env -i HOME="$HOME" USER="${USER:-root}" LANG=C.UTF-8 TERM=dumb
    PATH="$work/bare-python/bin:${CARGO_HOME:-$HOME/.cargo}/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
    PYTHONNOUSERSITE=1 CARGO_TARGET_DIR="$clone/target")
if "${env_fresh[@]}" python3 -c 'import numpy' 2>/dev/null; then
    echo "fresh-check: the bare Python still imports numpy; this check would prove nothing" >&2
    exit 1
fi

cd "$clone"
echo "fresh-check: clone of $(git rev-parse --short HEAD) in $clone"
t0=$(date +%s)
"${env_fresh[@]}" cargo run --release -- demo >"$work/demo.log" 2>&1 \
    || { tail -30 "$work/demo.log"; echo "fresh-check: the README's first command failed" >&2; exit 1; }
# It ends with the path of its report page, which exists.
page="$(tail -n1 "$work/demo.log" | sed -n 's/^Open the report: //p')"
test -n "$page" && test -f "$page" \
    || { tail -5 "$work/demo.log"; echo "fresh-check: the demo did not end with its report page's path" >&2; exit 1; }
t1=$(date +%s)
echo "fresh-check: README command 1 (cargo run --release -- demo) passed in $((t1 - t0)) s"
"${env_fresh[@]}" ./test.sh >"$work/test.log" 2>&1 \
    || { tail -40 "$work/test.log"; echo "fresh-check: the README's second command failed" >&2; exit 1; }
t2=$(date +%s)
echo "fresh-check: README command 2 (./test.sh) passed in $((t2 - t1)) s (logs in $work)"
