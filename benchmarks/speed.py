"""Speed and scale of the colony, with scikit-opt and a plain numpy Ant System.

Usage:
  python benchmarks/speed.py [--sizes 51,200,1002,1577,5915] [--ants 50,400] [--batches 1,8,32]
                             [--iters 5] [--no-baselines] [--robots 1]

For every instance size and ant count: compile time, construction ant-steps per second
(ants × targets ÷ seconds of construction alone), a full iteration (construct + update), peak
host memory (ru_maxrss) and, once per size, batch scaling (seeds in one solve_batch). Then, side
by side on the same instances and budgets, scikit-opt's ACA_TSP and a numpy Ant System
written the usual way (loop over ants, vectorised over nodes).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine

import sine_jax as sj
from sine_jax.colony.construct import construct, logits
from sine_jax.colony.types import Params, as_params
from sine_jax.solver import prepare, solve, solve_batch

NAMES = {51: "eil51", 200: "kroA200", 1002: "pr1002", 1577: "fl1577", 5915: "rl5915", 11849: "rl11849"}


def _instance(n):
    name = NAMES.get(n)
    try:
        return sj.load_tsplib(name) if name else sj.resolve_instance(f"uniform-{n}")
    except (OSError, ValueError):
        return sj.resolve_instance(f"uniform-{n}")


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def bench_construct(prep, reps=3):
    p = as_params(Params())
    tau = jnp.ones((prep.cfg.n_robots, prep.cfg.width, prep.cfg.width), jnp.float32)
    lg = logits(tau, prep.arrays, p)
    f = jax.jit(lambda k: construct(k, lg, prep.cfg, prep.arrays))
    t = time.perf_counter()
    f(jax.random.key(0)).block_until_ready()
    compile_s = time.perf_counter() - t
    t = time.perf_counter()
    for i in range(reps):
        f(jax.random.key(i + 1)).block_until_ready()
    return compile_s, (time.perf_counter() - t) / reps


def numpy_as(d, n_ants, iters, rng, alpha=1.0, beta=2.0, rho=0.1):
    """Ant System the usual way: a Python loop over ants, numpy over nodes."""
    n = d.shape[0]
    eta = 1.0 / (d + np.eye(n))
    tau = np.ones((n, n))
    for _ in range(iters):
        w = tau**alpha * eta**beta
        tours = np.empty((n_ants, n), int)
        for a in range(n_ants):
            visited = np.zeros(n, bool)
            cur = rng.integers(n)
            tours[a, 0] = cur
            visited[cur] = True
            for t in range(1, n):
                p = np.where(visited, 0.0, w[cur])
                cur = rng.choice(n, p=p / p.sum())
                tours[a, t] = cur
                visited[cur] = True
        L = d[tours, np.roll(tours, -1, 1)].sum(1)
        tau *= 1 - rho
        for a in range(n_ants):
            np.add.at(tau, (tours[a], np.roll(tours[a], -1)), 1.0 / L[a])
    return tours


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="51,200,1002,1577,5915")
    ap.add_argument("--ants", default="50,400")
    ap.add_argument("--batches", default="1,8,32")
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--robots", type=int, default=1)
    ap.add_argument("--no-baselines", action="store_true")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    ants = [int(a) for a in args.ants.split(",")]
    print(
        f"# Speed — {machine()}, {args.robots} robot(s), 20-candidate lists above 128 targets per robot, "
        f"{time.strftime('%Y-%m-%d')}"
    )
    print()
    print(
        "| n | ants | compile s | construction ant-steps/s | full iteration s "
        "| ant-steps/s (iteration) | peak MB |"
    )
    print("|---|---|---|---|---|---|---|")
    for n in sizes:
        inst = _instance(n)
        prob = sj.Problem.balanced(inst, args.robots)
        for A in ants:
            prep = prepare(prob, A, chunk=args.iters)
            comp, per = bench_construct(prep)
            solve(prob, "sine", seed=0, n_ants=A, n_iters=args.iters, prepared=prep)
            t = time.perf_counter()
            solve(prob, "sine", seed=1, n_ants=A, n_iters=args.iters, prepared=prep)
            it = (time.perf_counter() - t) / args.iters
            print(
                f"| {inst.n} | {A} | {comp:.1f} | {A * prob.n_targets / per:.3g} | {it:.3f} | "
                f"{A * prob.n_targets / it:.3g} | {peak_mb():.0f} |",
                flush=True,
            )
    print()
    print("| n | batch (seeds) | s per iteration of the whole batch | ant-steps/s |")
    print("|---|---|---|---|")
    for n in sizes:
        if n > 1577:
            continue
        inst = _instance(n)
        prob = sj.Problem.balanced(inst, args.robots)
        prep = prepare(prob, 50, chunk=args.iters)
        for b in [int(x) for x in args.batches.split(",")]:
            solve_batch(prob, "sine", seeds=range(b), n_ants=50, n_iters=args.iters, prepared=prep)
            t = time.perf_counter()
            solve_batch(prob, "sine", seeds=range(b, 2 * b), n_ants=50, n_iters=args.iters, prepared=prep)
            it = (time.perf_counter() - t) / args.iters
            print(f"| {inst.n} | {b} | {it:.3f} | {b * 50 * prob.n_targets / it:.3g} |", flush=True)
    if args.no_baselines:
        return
    print()
    print("| n | scikit-opt ACA_TSP ant-steps/s | numpy Ant System ant-steps/s |")
    print("|---|---|---|")
    try:
        import numpy

        if not hasattr(numpy, "int"):
            numpy.int = int  # scikit-opt 0.6.6 still uses the alias removed in numpy 2
        from sko.ACA import ACA_TSP
    except ImportError:
        ACA_TSP = None
    rng = np.random.default_rng(0)
    for n in sizes:
        if n > 1577:
            continue
        d = _instance(n).dist
        iters = 2 if n > 500 else 5
        sko = np.nan
        if ACA_TSP is not None:
            aca = ACA_TSP(
                func=lambda r, d=d: d[r, np.roll(r, -1)].sum(),
                n_dim=n,
                size_pop=50,
                max_iter=iters,
                distance_matrix=d,
            )
            t = time.perf_counter()
            aca.run()
            sko = 50 * n * iters / (time.perf_counter() - t)
        t = time.perf_counter()
        numpy_as(d, 50, 1, rng)
        nps = 50 * n / (time.perf_counter() - t)
        print(f"| {n} | {sko:.3g} | {nps:.3g} |", flush=True)


if __name__ == "__main__":
    main()
