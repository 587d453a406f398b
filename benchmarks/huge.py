"""sine+ at 100 000 targets: a valid answer within memory, against the BHH estimate.

Usage:
  python benchmarks/huge.py [--n 100000] [--robots 8] [--time 600] [--seed 0] [--save FILE]

Free cycles (no depot), λ = 1, defaults otherwise: ``sj.solve(prob, "sine+", lam=1,
time_limit=T)``. Prints the total (checked with ``sj.evaluate`` in float64), its ratio to the
Beardwood–Halton–Hammersley estimate of an optimal tour through all targets, 0.7124·√(n·A) with
A the generator's square (``scale²``), the peak host memory (``ru_maxrss``), and the time split
into host preparation, compilation and search. ``--save``: the routes as JSON.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import commit, machine

import sine_jax as sj

BHH = 0.7124


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--time", type=float, default=600.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--save", default=None)
    args = ap.parse_args()
    t0 = time.perf_counter()
    inst = sj.resolve_instance(f"uniform-{args.n}")
    prob = sj.Problem(inst, args.robots)
    res = sj.solve(prob, "sine+", lam=1.0, time_limit=args.time, seed=args.seed)
    wall = time.perf_counter() - t0
    ev = sj.evaluate(prob, res.routes, lam=1.0)
    area = float(inst.meta["scale"]) ** 2
    est = BHH * (args.n * area) ** 0.5
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    search = res.runtime - res.prepare_time - res.compile_time
    print(f"# sine+ at {args.n} targets — {machine()}, commit {commit()}, {time.strftime('%Y-%m-%d %H:%M')}")
    print()
    print(
        "| targets | robots | time limit s | total | BHH estimate | total / BHH | peak host GB "
        "| preparation s | compilation s | search s | wall s | colony iterations | ILS rounds |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rounds = len(res.history.get("ils_best", []))
    print(
        f"| {args.n} | {args.robots} | {args.time:.0f} | {ev.total:.1f} | {est:.1f} | {ev.total / est:.4f} "
        f"| {peak:.2f} | {res.prepare_time:.1f} | {res.compile_time:.1f} | {search:.1f} | {wall:.1f} "
        f"| {res.n_iters} | {rounds} |"
    )
    if args.save:
        Path(args.save).write_text(json.dumps([r.tolist() for r in res.routes]))


if __name__ == "__main__":
    main()
