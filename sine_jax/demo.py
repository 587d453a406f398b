"""A one-minute tour of the package: ``python -m sine_jax.demo --out out`` (``make demo``).

Builds an embedded instance (200 targets in Gaussian clusters, seeded, plus a central depot),
solves it for 4 robots with ``sine`` and, when registered, ``sine+`` on a small budget, prints
a comparison table (algorithm, total, max, J, time) and writes

* ``OUT/routes.png`` — each algorithm's routes (MST backbone dashed underneath);
* ``OUT/front.png`` — the total-vs-max front of a small λ-sweep (one batched run).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from . import plotting, priors
from ._configure import configure
from ._text import text_table
from .algorithms import ALGORITHMS
from .pareto import non_dominated, pareto
from .problem import Instance, Problem, generators
from .problem.instance import require_coords
from .solver import solve

N_TARGETS = 200
N_ROBOTS = 4
SEED = 7
LAMS = (0.0, 0.5, 1.0)
PARTITIONS = ("angle", "kmeans", "mst")


def demo_problem(n_targets: int = N_TARGETS, n_robots: int = N_ROBOTS, seed: int = SEED):
    """The demo's problem: ``clustered-{n}`` targets (seeded) and one shared depot at the centre
    of the square (node 0), every robot with ``⌊n/m⌋..⌈n/m⌉`` targets."""
    base = generators.clustered(n_targets, seed=seed)
    scale = float(base.meta.get("scale", 1000.0))
    xy = np.vstack([[scale / 2, scale / 2], require_coords(base, "(a generated instance has them)")])
    inst = Instance.from_coords(
        xy, name=f"demo-clustered-{n_targets}", generator="clustered", seed=seed, depot=0
    )
    return Problem.balanced(inst, n_robots, depots=0)


def run(
    out: str | Path = "out", n_iters: int = 100, n_ants: int = 20, front_iters: int = 40, quiet: bool = False
) -> dict:
    """Run the demo; return ``{"results": {name: Result}, "front": [Point], "files": [Path]}``.

    Draws with matplotlib's current backend (:func:`main`, the command, picks ``Agg``).
    """

    def say(*a):
        if not quiet:
            print(*a, flush=True)

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    problem = demo_problem()
    say(f"{problem!r}: {n_ants} ants × {n_iters} iterations per algorithm")
    algs = [a for a in ("sine", "sine+") if a in ALGORITHMS]
    results = {}
    for a in algs:
        results[a] = solve(problem, a, seed=0, n_ants=n_ants, n_iters=n_iters, lam=0.5)
        if results[a].stop_reason == "interrupted":
            break
    rows = [
        [a, f"{r.total:.1f}", f"{r.max:.1f}", f"{r.objective:.1f}", f"{r.runtime:.1f}"]
        for a, r in results.items()
    ]
    say(text_table(rows, ["algorithm", "total", "max", "J(0.5)", "time(s)"]))

    tree = priors.mst(problem)
    _fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 6), squeeze=False)
    for ax, (a, r) in zip(axes[0], results.items()):
        plotting.plot_routes(
            problem, r.routes, ax=ax, backbone=tree, title=f"{a}: total {r.total:.0f}, max {r.max:.0f}"
        )
    routes_png = out / "routes.png"
    plotting.savefig(axes[0, 0], routes_png)

    t = time.perf_counter()
    runs = pareto(
        problem,
        "sine",
        lams=LAMS,
        seed=0,
        partition=list(PARTITIONS),
        n_ants=10,
        n_iters=front_iters,
        all_points=True,
    )
    front = non_dominated(runs)
    say(
        f"front: λ ∈ {list(LAMS)} × partitions {list(PARTITIONS)} (one batched run each, "
        f"{time.perf_counter() - t:.1f}s): {len(front)} non-dominated points"
    )
    for p in front:
        say(f"  λ={p.lam:<4g} {p.partition:<6} total={p.total:8.1f}  max={p.max:7.1f}")
    ref = {f"{a} (λ=0.5, {n_iters} it)": (r.total, r.max) for a, r in results.items()}
    others = [p for p in runs if all(p is not q for q in front)]
    ax = plotting.plot_pareto(
        front, reference=ref, label="sine λ-front", title=problem.instance.name, dominated=others
    )
    front_png = out / "front.png"
    plotting.savefig(ax, front_png)
    say(f"wrote {routes_png} and {front_png}")
    return {"results": results, "front": front, "files": [routes_png, front_png]}


def main(argv=None) -> int:
    """``python -m sine_jax.demo [--out DIR] [--iters N] [--ants K]``."""
    p = argparse.ArgumentParser(prog="python -m sine_jax.demo", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out", help="output folder (default out)")
    p.add_argument("--iters", type=int, default=100, help="iterations per algorithm (default 100)")
    p.add_argument("--ants", type=int, default=20, help="ants per iteration (default 20)")
    p.add_argument("--front-iters", type=int, default=40, help="iterations of the λ-sweep (default 40)")
    p.add_argument("--no-cache", action="store_true", help="keep nothing on disk (compiled programs, priors)")
    a = p.parse_args(argv)
    matplotlib.use("Agg")  # files only, no window
    configure(cache=not a.no_cache)
    t = time.perf_counter()
    run(a.out, n_iters=a.iters, n_ants=a.ants, front_iters=a.front_iters)
    print(f"demo done in {time.perf_counter() - t:.1f}s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
