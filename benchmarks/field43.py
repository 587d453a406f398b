"""The 43-point lat/lon field task of a new user, in one CLI command with defaults, against the
best of several long runs.

    python benchmarks/field43.py [--runs 5] [--time 60]

The task: ``notebooks/data/terra_nova_43.csv`` (40 land targets near Terra Nova Bay and 3
coastal starts, labels ``coast_1..3``), 3 robots, one from each start, minimise the longest
route (λ = 0). The command is

    sine-jax solve terra_nova_43.csv --robots 3 --depots coast_1,coast_2,coast_3 --lam 0
        --json … --geojson … --csv … --html …

with nothing else set (sine+, its default effort), run in a fresh process. The reference is
the best max route of ``--runs`` runs of ``sj.solve(..., lam=0, time_limit=--time)`` (seeds
0, 1, …), in this process. Every solution is checked with ``sj.evaluate``; the exports are
read back (JSON with ``sj.read_json``, GeoJSON and CSV parsed). Prints a table (km, s).
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._common import machine  # noqa: E402

CSV = ROOT / "notebooks" / "data" / "terra_nova_43.csv"
DEPOTS = ["coast_1", "coast_2", "coast_3"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="reference runs (seeds 0..runs-1)")
    ap.add_argument("--time", type=float, default=60.0, help="seconds per reference run")
    args = ap.parse_args(argv)
    import sine_jax as sj

    inst = sj.resolve_instance(str(CSV))
    prob = sj.Problem(inst, 3, depots=DEPOTS)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d)
        files = {k: out / f"field.{k}" for k in ("json", "geojson", "csv", "html")}
        cmd = [
            sys.executable,
            "-m",
            "sine_jax.cli",
            "solve",
            str(CSV),
            "--robots",
            "3",
            "--depots",
            ",".join(DEPOTS),
            "--lam",
            "0",
            "--no-progress",
        ]
        for k, p in files.items():
            cmd += [f"--{k}", str(p)]
        t = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - t
        if p.returncode:
            print(p.stderr, file=sys.stderr)
            return 1
        rec = sj.read_json(files["json"], prob)
        ev = sj.evaluate(prob, rec["routes"], lam=0.0)
        fc = json.loads(files["geojson"].read_text())
        n_lines = sum(f["geometry"]["type"] == "LineString" for f in fc["features"])
        rows = list(csv.DictReader(files["csv"].open()))
        assert n_lines == 3 and len({r["label"] for r in rows if r["kind"] == "target"}) == 40
        assert "leaflet" in files["html"].read_text(encoding="utf-8").lower()
        default = {
            "max": ev.max,
            "total": ev.total,
            "wall": wall,
            "runtime": rec["runtime"],
            "stop": rec["stop_reason"],
        }
    ref = []
    for seed in range(args.runs):
        r = sj.solve(prob, lam=0.0, time_limit=args.time, seed=seed)
        e = sj.evaluate(prob, r.routes, lam=0.0)
        ref.append((e.max, e.total, r.runtime, seed))
        print(f"  reference seed {seed}: max {e.max / 1000:.3f} km in {r.runtime:.1f} s", file=sys.stderr)
    best = min(ref, key=lambda r: (r[0], r[3]))  # the lowest max, the first seed that found it
    gap = 100 * (default["max"] / best[0] - 1)
    print(f"# field43: {CSV.name}, 3 robots from coast_1..3, λ = 0 (min-max); {machine()}")
    print()
    print("| run | max (km) | total (km) | time (s) | note |")
    print("|---|---|---|---|---|")
    print(
        f"| CLI defaults (one command) | {default['max'] / 1000:.3f} | {default['total'] / 1000:.3f} | "
        f"{default['wall']:.1f} wall ({default['runtime']:.1f} solve) | stop {default['stop']} |"
    )
    for mx, tot, rt, seed in ref:
        star = " (best)" if (mx, tot, rt, seed) == best else ""
        print(
            f"| sine+ seed {seed}, time_limit {args.time:g} s | {mx / 1000:.3f} | {tot / 1000:.3f} | "
            f"{rt:.1f} | {star} |"
        )
    print()
    print(
        f"defaults vs best of {args.runs} × {args.time:g} s: {gap:+.2f} % on the max route "
        f"(target ≤ +2 %); exports JSON, GeoJSON, CSV, HTML written and read back"
    )
    return 0 if gap <= 2.0 else 3


if __name__ == "__main__":
    sys.exit(main())
