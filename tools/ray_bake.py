#!/usr/bin/env python3
"""A bake split by region, fanned out over a Ray cluster, then merged.

    python tools/ray_bake.py --parts N --out scene.dpscene [--address ADDR | --workers K]
        [--dragonpath PATH] [--compare] -- <dragonpath bake arguments, without --out>

Each of the N parts runs `dragonpath bake <arguments> --region I/N` as a Ray task on a worker
(one CPU each unless --cpus-per-part says otherwise). The task gets the dragonpath binary and
every file the bake arguments name (a model, a mesh, an OSM extract) through Ray's object
store, so workers need no shared file system, only the same OS and CPU architecture as this
machine. The parts come back as bytes and `dragonpath merge` joins them here: the same file a
single bake writes, bit for bit.

--address: an existing cluster (`auto` on a node of a cluster started with `ray start` or
`ray up`); without it, a local cluster of --workers CPUs is started and stopped.
--compare: also bake once in this process, time it, check the merged file equals it byte for
byte, and report the speed-up and the overhead per part and per region.

Prints one JSON object on stdout; exits 1 if a part fails or --compare finds a difference.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import ray


def _bake_part(binary: bytes, files: dict, args: list, part: int, parts: int):
    """Runs on a worker: writes the shipped binary and input files to a scratch directory,
    bakes share `part` (1-based) of `parts`, returns (file bytes, bake JSON, seconds)."""
    d = tempfile.mkdtemp(prefix="dp-ray-part-")
    try:
        exe = os.path.join(d, "dragonpath")
        with open(exe, "wb") as f:
            f.write(binary)
        os.chmod(exe, 0o755)
        local = {}
        for k, (name, data) in files.items():
            # Under its own name (a model's name is part of the scene's provenance).
            os.makedirs(os.path.join(d, str(k)))
            p = os.path.join(d, str(k), name)
            with open(p, "wb") as f:
                f.write(data)
            local[k] = p
        argv = [local.get(i, a) for i, a in enumerate(args)]
        out = os.path.join(d, "part.dpscene")
        t = time.monotonic()
        r = subprocess.run(
            [exe, "bake", *argv, "--region", f"{part}/{parts}", "--out", out, "--json"],
            capture_output=True,
            text=True,
        )
        secs = time.monotonic() - t
        if r.returncode != 0:
            raise RuntimeError(f"part {part}/{parts} failed: {r.stderr.strip()}")
        with open(out, "rb") as f:
            return f.read(), json.loads(r.stdout), secs
    finally:
        shutil.rmtree(d, ignore_errors=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", type=int, required=True, help="shares of the regions (one Ray task each)")
    ap.add_argument("--out", required=True, help="the merged .dpscene")
    ap.add_argument("--address", help="an existing Ray cluster (e.g. auto); default: a local one")
    ap.add_argument("--workers", type=int, default=2, help="CPUs of the local cluster (default 2)")
    ap.add_argument("--cpus-per-part", type=float, default=1.0)
    ap.add_argument("--dragonpath", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "dragonpath"))
    ap.add_argument("--compare", action="store_true", help="bake once here too and check the bytes")
    ap.add_argument("bake_args", nargs=argparse.REMAINDER, help="-- then the bake arguments")
    a = ap.parse_args()
    bake_args = a.bake_args[1:] if a.bake_args[:1] == ["--"] else a.bake_args
    if not (1 <= a.parts <= 65536):
        ap.error("--parts must be 1..65536")
    flag = lambda x: x.split("=", 1)[0]  # noqa: E731  (--name=value and --name value alike)
    if any(flag(x) in ("--out", "--region") for x in bake_args):
        ap.error("give --out to this script, and no --region: the parts are its job")
    if not any(flag(x) == "--region-size" for x in bake_args):
        # The parts' default; the single bake of --compare must store by the same regions.
        bake_args += ["--region-size", "64"]
    binary_path = os.path.realpath(a.dragonpath)
    with open(binary_path, "rb") as f:
        binary = f.read()
    # Every argument that names an existing file is shipped to the workers; `--name=FILE` is
    # split into `--name FILE` first.
    bake_args = [y for x in bake_args for y in (x.split("=", 1) if x.startswith("--") and "=" in x else [x])]
    files = {
        i: (os.path.basename(x), open(x, "rb").read())
        for i, x in enumerate(bake_args)
        if not x.startswith("-") and os.path.isfile(x)
    }

    t_init = time.monotonic()
    if a.address:
        ray.init(address=a.address, logging_level="ERROR")
    else:
        ray.init(num_cpus=a.workers, include_dashboard=False, logging_level="ERROR")
    init_s = time.monotonic() - t_init
    d = tempfile.mkdtemp(prefix="dp-ray-merge-")
    try:
        task = ray.remote(num_cpus=a.cpus_per_part, max_retries=1)(_bake_part)
        t = time.monotonic()
        binary_ref, files_ref = ray.put(binary), ray.put(files)
        part_of = {task.remote(binary_ref, files_ref, bake_args, i, a.parts): i for i in range(1, a.parts + 1)}
        # Drained as parts finish (ray.wait), each written out at once: the driver never holds
        # all parts in memory.
        pending, results, paths = list(part_of), {}, []
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            data, stats, secs = ray.get(done[0])
            i = part_of[done[0]]
            p = os.path.join(d, f"part-{i}.dpscene")
            with open(p, "wb") as f:
                f.write(data)
            paths.append(p)
            results[i] = (stats, secs)
            del data
        fan_out_s = time.monotonic() - t
        ray.shutdown()
        results = [(None, *results[i]) for i in range(1, a.parts + 1)]
        t = time.monotonic()
        m = subprocess.run([binary_path, "merge", *paths, "--out", a.out, "--json"], capture_output=True, text=True)
        if m.returncode != 0:
            print(m.stderr, file=sys.stderr)
            return 1
        merge_s = time.monotonic() - t
        info = json.loads(
            subprocess.run([binary_path, "info", a.out, "--json"], capture_output=True, text=True, check=True).stdout
        )
        regions = info.get("regions", {}).get("count", 0)
        report = {
            "parts": a.parts,
            "regions": regions,
            "cluster": a.address or f"local, {a.workers} CPUs",
            "ray_init_s": init_s,
            "fan_out_s": fan_out_s,
            "merge_s": merge_s,
            "wall_s": fan_out_s + merge_s,
            "part_s": [r[2] for r in results],
            "part_images": [r[1].get("predicted", {}).get("images") for r in results],
            "file_bytes": os.path.getsize(a.out),
        }
        if a.compare:
            single = os.path.join(d, "single.dpscene")
            t = time.monotonic()
            subprocess.run([binary_path, "bake", *bake_args, "--out", single, "--json"], capture_output=True, check=True)
            single_s = time.monotonic() - t
            with open(single, "rb") as f1, open(a.out, "rb") as f2:
                same = f1.read() == f2.read()
            total = sum(report["part_s"])
            report.update(
                {
                    "single_s": single_s,
                    "bit_exact": same,
                    "speed_up": single_s / report["wall_s"],
                    # What splitting adds: the parts' summed time beyond one bake's.
                    "overhead_per_part_s": (total - single_s) / a.parts,
                    "overhead_per_region_ms": 1e3 * (total - single_s) / max(regions, 1),
                }
            )
        print(json.dumps(report, indent=2))
        return 0 if report.get("bit_exact", True) else 1
    finally:
        ray.shutdown()  # a no-op when already down
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
