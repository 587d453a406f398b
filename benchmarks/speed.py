"""Speed and scale of the colony, with scikit-opt and a plain numpy Ant System.

Usage:
  python benchmarks/speed.py [--sizes 51,200,1002,1577,5915] [--ants 50,400] [--batches 1,8,32]
                             [--iters 5] [--reps 3] [--no-baselines] [--robots 1] [--batch-max-n 1577]
                             [--plus-sizes 1002] [--json OUT] [--layout auto|dense]

For every instance size and ant count: compile time, construction ant-steps per second
(ants × targets ÷ seconds of construction alone), a full iteration (construct + update, at
steady state: see ``per_iteration``; every timing the least of ``--reps`` runs), peak
host memory (ru_maxrss) and peak device memory (the accelerator's ``peak_bytes_in_use``; "-" on
a CPU) and, for sizes up to ``--batch-max-n``, batch scaling (seeds in one solve_batch). For
``--plus-sizes``: sine+'s colony iterations and ILS rounds per second (4 robots, one shared
depot). Then, side by side on the same instances and budgets, scikit-opt's ACA_TSP and a numpy
Ant System written the usual way (loop over ants, vectorised over nodes). ``--json`` also writes
every row as JSON (what benchmarks/gpu.sh keeps).
"""

from __future__ import annotations

import argparse
import json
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


def device_peak_mb() -> float | None:
    """The accelerator's peak bytes in use so far (MB), or None on a CPU backend."""
    dev = jax.devices()[0]
    if dev.platform == "cpu":
        return None
    stats = dev.memory_stats() or {}
    peak = stats.get("peak_bytes_in_use")
    return None if peak is None else peak / 2**20


def _mb(x: float | None) -> str:
    return "-" if x is None else f"{x:.0f}"


def bench_construct(prep, reps=5):
    p = as_params(Params())
    tau = jnp.ones(prep.arrays.log_eta.shape, jnp.float32)  # (m, W, W), or (m, W, K) sparse
    lg = logits(tau, prep.arrays, p)
    # the arrays are arguments, as in the solver (captured as constants, XLA would fold
    # operations on them at compile time: minutes and gigabytes on rl11849)
    f = jax.jit(lambda k, lg, arrays: construct(k, lg, prep.cfg, arrays))
    t = time.perf_counter()
    f(jax.random.key(0), lg, prep.arrays).block_until_ready()
    compile_s = time.perf_counter() - t
    return compile_s, least(lambda i: f(jax.random.key(i), lg, prep.arrays).block_until_ready(), reps)


def least(run, reps: int) -> float:
    """The least wall time of ``reps`` calls ``run(s)``, s = 1 … reps (seeds differ; the same
    compiled code): the VM's minute-to-minute noise (±30 %) only ever adds time."""
    best = float("inf")
    for s in range(1, reps + 1):
        t = time.perf_counter()
        run(s)
        best = min(best, time.perf_counter() - t)
    return best


def per_iteration(run, args) -> float:
    """Seconds per iteration at steady state: ``run(seed, n_iters)`` timed at ``4·iters`` and at
    ``iters`` iterations (each the least of ``--reps`` runs after a warm-up), the difference over
    ``3·iters``. What a call costs once (the first chunk's dispatch, τ0 and the seed deposit, the
    result on the host) cancels out; every iteration's construction and update remain."""
    n = args.iters
    run(0, 4 * n)  # compile and warm both lengths (one chunk of n iterations, run 4 or 1 times)
    long = least(lambda s: run(s, 4 * n), args.reps)
    short = least(lambda s: run(s, n), args.reps)
    return max(long - short, 1e-9) / (3 * n)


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
    ap.add_argument("--reps", type=int, default=3, help="timed runs per figure (the least is kept)")
    ap.add_argument("--robots", type=int, default=1)
    ap.add_argument("--no-baselines", action="store_true")
    ap.add_argument("--batch-max-n", type=int, default=1577, help="largest size of the batch table")
    ap.add_argument("--plus-sizes", default="", help="sizes for sine+'s iterations/s (e.g. 1002)")
    ap.add_argument("--json", default=None, help="also write every row as JSON lines here")
    ap.add_argument(
        "--layout",
        choices=["auto", "dense"],
        default="auto",
        help="the colony's layout: auto (sparse wherever candidate lists are on) or dense",
    )
    args = ap.parse_args()
    # XLA's CPU kernels as a solving program has them (before the backend starts); no disk
    # cache, so that every compile time is a compilation
    sj.configure(cache=False, cpu_kernels=True)
    sparse = "auto" if args.layout == "auto" else False
    sizes = [int(s) for s in args.sizes.split(",")]
    ants = [int(a) for a in args.ants.split(",")]
    rows = []

    def keep(table, **row):
        rows.append({"table": table, **row})
        if args.json:
            Path(args.json).write_text("".join(json.dumps(r) + "\n" for r in rows))

    dev = jax.devices()[0]
    print(
        f"# Speed — {machine()}, device {dev.device_kind} ({dev.platform}), {args.robots} robot(s), "
        f"20-candidate lists above 128 targets per robot, {args.layout} layout, {time.strftime('%Y-%m-%d')}"
    )
    print()
    print(
        "| n | ants | compile s | construction ant-steps/s | full iteration s "
        "| ant-steps/s (iteration) | peak host MB | peak device MB |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n in sizes:
        inst = _instance(n)
        prob = sj.Problem.balanced(inst, args.robots)
        for A in ants:
            prep = prepare(prob, A, chunk=args.iters, sparse=sparse)
            comp, per = bench_construct(prep)
            kw = dict(n_ants=A, prepared=prep)
            it = per_iteration(
                lambda s, i, prob=prob, kw=kw: solve(prob, "sine", seed=s, n_iters=i, **kw), args
            )
            dmb = device_peak_mb()
            print(
                f"| {inst.n} | {A} | {comp:.1f} | {A * prob.n_targets / per:.3g} | {it:.3f} | "
                f"{A * prob.n_targets / it:.3g} | {peak_mb():.0f} | {_mb(dmb)} |",
                flush=True,
            )
            keep(
                "single",
                n=inst.n,
                ants=A,
                compile_s=comp,
                construct_steps_s=A * prob.n_targets / per,
                iteration_s=it,
                steps_s=A * prob.n_targets / it,
                peak_host_mb=peak_mb(),
                peak_device_mb=dmb,
            )
    print()
    print("| n | batch (seeds) | s per iteration of the whole batch | ant-steps/s | peak device MB |")
    print("|---|---|---|---|---|")
    for n in sizes:
        if n > args.batch_max_n:
            continue
        inst = _instance(n)
        prob = sj.Problem.balanced(inst, args.robots)
        prep = prepare(prob, 50, chunk=args.iters, sparse=sparse)
        for b in [int(x) for x in args.batches.split(",")]:
            kw = dict(n_ants=50, prepared=prep)
            it = per_iteration(
                lambda s, i, b=b, prob=prob, kw=kw: solve_batch(
                    prob, "sine", seeds=range(s * b, s * b + b), n_iters=i, **kw
                ),
                args,
            )
            dmb = device_peak_mb()
            print(
                f"| {inst.n} | {b} | {it:.3f} | {b * 50 * prob.n_targets / it:.3g} | {_mb(dmb)} |", flush=True
            )
            keep(
                "batch",
                n=inst.n,
                batch=b,
                iteration_s=it,
                steps_s=b * 50 * prob.n_targets / it,
                peak_device_mb=dmb,
            )
    plus = [int(x) for x in args.plus_sizes.split(",") if x.strip()]
    if plus:
        print()
        print("| n | sine+ colony iterations/s | sine+ ILS rounds/s | peak device MB |")
        print("|---|---|---|---|")
    for n in plus:
        prob = sj.Problem(_instance(n), 4, depots=0)
        kw = dict(n_ants=50, seed=0)

        def took(prob=prob, kw=kw, **more) -> float:  # the least of --reps runs
            return least(lambda _: sj.solve(prob, "sine+", **kw, **more), args.reps)

        took(n_iters=41, ils_steps=41)  # compile every chunk the runs below use
        # differences of two runs (each the least of --reps): the host preparation cancels out
        col = 40 / (took(n_iters=41, ils_steps=1) - took(n_iters=1, ils_steps=1))
        ils = 40 / (took(n_iters=1, ils_steps=41) - took(n_iters=1, ils_steps=1))
        r = sj.solve(prob, "sine+", n_iters=1, ils_steps=1, **kw)
        dmb = device_peak_mb()
        print(f"| {prob.n} | {col:.3g} | {ils:.3g} | {_mb(dmb)} |", flush=True)
        keep("plus", n=prob.n, colony_it_s=col, ils_rounds_s=ils, peak_device_mb=dmb, total=r.total)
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
