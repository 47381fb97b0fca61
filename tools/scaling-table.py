#!/usr/bin/env python3
"""The README's scaling table: `dragonpath bench --json` on each scene, one after another, as a
Markdown table (leaves → cold/warm plan, first request, engine-loop call costs, memory).

    tools/scaling-table.py [--frames N] [--runs N] [--scene NAME=FILE ...] [--presets small,campus,city]

Needs a release build (`cargo build --release`); writes each report to target/bench-NAME.json.
"""
import argparse
import json
import pathlib
import subprocess
import sys

root = pathlib.Path(__file__).resolve().parent.parent
ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=10000)
ap.add_argument("--runs", type=int, default=30)
ap.add_argument("--presets", default="small,campus,city")
ap.add_argument("--scene", action="append", default=[], help="NAME=FILE of a scene file")
ap.add_argument("--bin", default=str(root / "target/release/dragonpath"))
a = ap.parse_args()

jobs = [(p, ["--preset", p]) for p in a.presets.split(",") if p]
for s in a.scene:
    name, _, f = s.partition("=")
    jobs.append((name, ["--scene", f]))

rows = []
for name, args in jobs:
    out = root / "target" / f"bench-{name}.json"
    cmd = [a.bin, "bench", *args, "--runs", str(a.runs), "--frames", str(a.frames), "--json"]
    print("running:", " ".join(cmd), file=sys.stderr)
    r = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    out.write_text(json.dumps(r, indent=1))
    rows.append((name, r))


def f(v, digits=1):
    return "–" if v is None else f"{v:.{digits}f}"


print("| scene | leaves | cold plan p50 / p90 / max ms | warm replan p50 / p90 / max ms | "
      "first request ms | request_replan p50 / p99 / max µs | poll p99 µs | "
      "heap: scene + setup / per planner MiB |")
print("|---|---|---|---|---|---|---|---|")
for name, r in rows:
    c, w = r["cold_plan_ms"], r["warm_replan_ms"]
    e = r["engine_loop"]
    q, p = e["request_replan_us"], e["poll_us"]
    m = r["first_request"]["memory_mib"]
    print(f"| {name} | {r['leaves']:,} | {f(c['p50'])} / {f(c['p90'])} / {f(c['max'])} | "
          f"{f(w['p50'])} / {f(w['p90'])} / {f(w['max'])} | "
          f"{f(r['first_request']['first_request_ms'])} | "
          f"{f(q['p50'])} / {f(q['p99'])} / {f(q['max'])} | {f(p['p99'], 2)} | "
          f"{f(m['scene_loaded'] + m['per_scene_setup_and_first_planner'])} / "
          f"{f(m['second_planner'], 2)} |")
