"""Payloads (demands that differ, one capacity per robot) solved by sine+ against PyVRP ILS at
the same wall time, on the same problem, both solutions re-scored by ``sj.evaluate``.

    python benchmarks/payload.py run|table [--time 20] [--seeds 0,1,2] [--cells C101.100.10,..]
                                 [--prizes] [--store benchmarks/payload.jsonl.gz]

The cells are Solomon VRPTW instances of ``../shared/vrptw`` (``$SINE_JAX_VRPTW``, default
``$SINE_JAX_DATA/../vrptw``) read by ``sj.load_vrptw`` with their **time windows and dwell times
dropped** — capacitated VRPs with the file's demands, ``CAPACITY`` and fleet (``VEHICLES``;
every robot visits at least one target, and PyVRP's vehicles are made to be used too, as
``_live_peers.pyvrp_eps`` does for bounds) — because sine+ does not search under time windows
yet (issue #36). Distances: the file's (``FLOOR_2D`` tenths). Min-sum (``λ = 1``).

Per cell and seed: PyVRP ILS first (``T`` seconds of wall time, its model build included), then
``sj.solve(prob, "sine+", lam=1, time_limit=W)`` with ``W`` PyVRP's measured wall time (the
compile cache warmed by an untimed 1-s solve of the cell first). Every run is a row of the
store (routes included), a failed or infeasible one too. No sine+ default was chosen on these
cells: all are held out.

``--prizes`` (prize collecting): every customer optional, with a reward drawn once per cell
(:func:`rewards`: uniform in [0, its distance from the depot), generator seeded by the cell's
name, stored in each record), PyVRP given them as optional clients' prizes (scaled as its
distances). Both sides are then scored as PyVRP scores itself: total distance plus the rewards
of the customers left out (``sj.evaluate``'s ``total − prize`` plus every reward).

Printed: per cell, each side's mean total (with ``--prizes``: that score) over the seeds, the
ratio sine+ / PyVRP (mean of the per-seed ratios) and its worst seed; the geometric mean of the
cells' ratios.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import commit, machine
from _live_peers import pyvrp_eps

import sine_jax as sj

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STORE = ROOT / "benchmarks" / "payload.jsonl.gz"
#: The cells: Solomon files (clustered, random, mixed; short and long horizons).
CELLS = ("C101.100.10", "R101.100.20", "RC101.100.15", "R201.100.8")


def vrptw_dir() -> Path:
    env = os.environ.get("SINE_JAX_VRPTW")
    if env:
        return Path(env)
    data = os.environ.get("SINE_JAX_DATA", str(ROOT.parent / "shared" / "tsplib"))
    return Path(data).resolve().parent / "vrptw"


def cell_problem(name: str, prizes: bool = False) -> sj.Problem:
    """The cell's capacitated VRP: the Solomon file, windows and dwell times dropped; with
    ``prizes`` every customer optional with its :func:`rewards`."""
    p = sj.load_vrptw(vrptw_dir() / "Solomon_100" / f"{name}.vrptw")
    p = p.replace(windows=None, service=None)
    if prizes:
        fixed = np.zeros(p.n, dtype=bool)
        fixed[list(p.fixed_nodes)] = True  # the depot: required, no reward
        p = p.replace(prizes=tuple(rewards(name, p).tolist()), required=tuple(fixed.tolist()))
    return p


def rewards(name: str, p: sj.Problem) -> np.ndarray:
    """Each customer's reward: uniform in [0, its distance from the depot) (rounded to 0.1),
    drawn once from a generator seeded by the cell's name; 0 on the depot."""
    rng = np.random.default_rng(sum(name.encode()))
    dep = int(p.robot_depots[0])
    d = p.instance.distance_matrix()[dep]
    r = np.round(rng.uniform(0.0, 1.0, p.n) * d, 1)
    r[dep] = 0.0
    return r


def score(ev, prob) -> float:
    """What is compared: the total, plus (optional targets) the rewards left out."""
    if prob.required is None:
        return float(ev.total)
    return float(ev.total - ev.prize + prob.prize.sum())


def _ours(prob, seconds: float, seed: int) -> dict:
    t0 = time.perf_counter()
    try:
        r = sj.solve(prob, "sine+", lam=1.0, time_limit=seconds, seed=seed, progress=False)
        wall = time.perf_counter() - t0
        ev = sj.evaluate(prob, r.routes, check=False)
        return {
            "status": "ok" if ev.feasible else "infeasible",
            "error": "; ".join(ev.violations),
            "wall": wall,
            "score": score(ev, prob),
            "total": float(ev.total),
            "max": float(ev.max),
            "routes": [[int(x) for x in q] for q in r.routes],
        }
    except Exception as e:  # our failure is a row too
        return {"status": "failed", "error": f"{type(e).__name__}: {e}", "wall": time.perf_counter() - t0}


def run(args) -> int:
    store = Path(args.store)
    stamp = {"commit": commit(), "machine": machine(), "time": args.time}
    for cell in args.cells.split(","):
        prob = cell_problem(cell, args.prizes)
        sj.solve(prob, "sine+", lam=1.0, time_limit=1.0, seed=0, progress=False)  # untimed warm-up
        for seed in (int(s) for s in args.seeds.split(",")):
            peer = pyvrp_eps(prob, None, args.time, seed)
            peer_rec = peer.record()
            if peer.routes is not None:
                peer_rec["score"] = score(sj.evaluate(prob, peer.routes, check=False), prob)
            ours = _ours(prob, peer.wall, seed)
            row = {"cell": cell, "n": prob.n_targets, "m": prob.n_robots, "seed": seed, **stamp}
            row.update(prizes=prob.prize.tolist() if args.prizes else None, peer=peer_rec, ours=ours)
            with gzip.open(store, "at") as f:
                f.write(json.dumps(row) + "\n")
            print(
                f"{cell} seed {seed}: PyVRP {peer.status} {peer_rec.get('score')} in {peer.wall:.1f} s; "
                f"sine+ {ours['status']} {ours.get('score')} in {ours['wall']:.1f} s",
                flush=True,
            )
    return table(args)


def table(args) -> int:
    store = Path(args.store)
    rows = []
    if store.exists():
        with gzip.open(store, "rt") as f:
            rows = [json.loads(x) for x in f]
    rows = [r for r in rows if r["time"] == args.time and bool(r.get("prizes")) == args.prizes]
    what = "distance + rewards left" if args.prizes else "total"
    print(f"| cell | n | robots | seeds | PyVRP ILS {what} | sine+ {what} | sine+ / PyVRP | worst | T s |")
    print("|---|---|---|---|---|---|---|---|---|")
    ratios = []
    for cell in args.cells.split(","):
        rs = [r for r in rows if r["cell"] == cell]
        if not rs:
            continue
        n, m = rs[0]["n"], rs[0]["m"]
        ok = [r for r in rs if r["peer"]["status"] == "ok" and r["ours"]["status"] == "ok"]
        key = lambda side: side.get("score", side["total"])  # noqa: E731 (older rows: the total)
        per = [key(r["ours"]) / key(r["peer"]) for r in ok]
        bad = len(rs) - len(ok)
        peer_t = np.mean([key(r["peer"]) for r in ok]) if ok else math.nan
        ours_t = np.mean([key(r["ours"]) for r in ok]) if ok else math.nan
        ratio = float(np.mean(per)) if per else math.nan
        if per:
            ratios.append(ratio)
        note = f" ({bad} failed / infeasible)" if bad else ""
        print(
            f"| {cell} | {n} | {m} | {len(rs)}{note} | {peer_t:.1f} | "
            f"{ours_t:.1f} | {ratio:.4f} | {max(per) if per else math.nan:.4f} | {args.time:g} |"
        )
    if ratios:
        print(f"geometric mean sine+/PyVRP {math.exp(np.mean(np.log(ratios))):.4f} over {len(ratios)} cells")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("run", "table"))
    ap.add_argument("--time", type=float, default=20.0, help="T: PyVRP's wall seconds per run")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--cells", default=",".join(CELLS))
    ap.add_argument("--prizes", action="store_true", help="every customer optional, with a reward")
    ap.add_argument("--store", default=str(DEFAULT_STORE))
    args = ap.parse_args(argv)
    return run(args) if args.command == "run" else table(args)


if __name__ == "__main__":
    raise SystemExit(main())
