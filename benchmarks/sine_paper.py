"""Faithful SINE at the paper's settings on the paper's TSPLIB instances, next to its numbers.

Usage:
  python benchmarks/sine_paper.py quality [--iters 200 --seeds 3 --instances eil51,st70]
  python benchmarks/sine_paper.py speed

quality: free cycles with ⌊n/m⌋..⌈n/m⌉ targets per robot, m ∈ {2, 4, 8}, 50 ants, α=1, β=2,
ρ=0.1, the angle partition. Metric by metric, as the paper reports them: the mean total of
λ = 1 runs and the mean max of λ = 0 runs (both in one solve_batch call per cell).
speed: construction ant-steps per second (ants × targets per iteration ÷ seconds) for eil51
and pr1002 with 50 ants, next to scikit-opt's ACA_TSP on the same instance and budget.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, paper_instances, paper_table

import sine_jax as sj
from sine_jax.solver import prepare, solve, solve_batch


def quality(args) -> None:
    paper = paper_table()
    names = args.instances.split(",") if args.instances else paper_instances()
    print(
        f"# SINE (faithful) vs the paper — {machine()}; {args.iters} iterations × 50 ants, "
        f"{args.seeds} seeds, partition={args.partition}, {time.strftime('%Y-%m-%d')}"
    )
    print()
    print("| instance | m | ours total | paper total | ratio | ours max | paper max | ratio | s/cell |")
    print("|---|---|---|---|---|---|---|---|---|")
    ratios_t, ratios_m = [], []
    for name in names:
        inst = sj.load_tsplib(name)
        for m in (2, 4, 8):
            jax.clear_caches()  # stay under the kernel memory-map limit in long runs (XLA CPU JIT)
            prob = sj.Problem.balanced(inst, m)
            t0 = time.perf_counter()
            res = solve_batch(
                prob,
                "sine",
                seeds=range(args.seeds),
                lams=[1.0, 0.0],
                n_ants=50,
                n_iters=args.iters,
                partition=args.partition,
            )
            dt = time.perf_counter() - t0
            tot = np.mean([r.total for r in res if r.params["lam"] == 1.0])
            mx = np.mean([r.max for r in res if r.params["lam"] == 0.0])
            pt = paper.get((name, m, "total", "SINE"), (np.nan, 0))[0]
            pm = paper.get((name, m, "max", "SINE"), (np.nan, 0))[0]
            ratios_t.append(tot / pt)
            ratios_m.append(mx / pm)
            print(
                f"| {name} | {m} | {tot:.4g} | {pt:.4g} | {tot / pt:.3f} "
                f"| {mx:.4g} | {pm:.4g} | {mx / pm:.3f} | {dt:.0f} |",
                flush=True,
            )
    print()
    print(f"median ratio ours/paper: total {np.nanmedian(ratios_t):.3f}, max {np.nanmedian(ratios_m):.3f}")


def _steps_per_s(prob, n_ants, iters, candidates):
    prep = prepare(prob, n_ants, candidates=candidates, chunk=iters)
    solve(prob, "sine", seed=0, n_ants=n_ants, n_iters=iters, prepared=prep)  # compile
    t = time.perf_counter()
    solve(prob, "sine", seed=1, n_ants=n_ants, n_iters=iters, prepared=prep)
    dt = time.perf_counter() - t
    return n_ants * prob.n_targets * iters / dt, dt / iters


def speed(args) -> None:
    print(f"# Colony speed — {machine()}, 50 ants, {time.strftime('%Y-%m-%d')}")
    print()
    print("| instance | robots | construction | ant-steps/s (full iteration) | ms / iteration |")
    print("|---|---|---|---|---|")
    for name, iters in (("eil51", 200), ("pr1002", 20)):
        inst = sj.load_tsplib(name)
        for m in (1, 2, 8):
            prob = sj.Problem.balanced(inst, m)
            for cand in (0, 20):
                iters_ = 2 if name == "pr1002" and m == 1 and cand == 0 else iters
                sps, per = _steps_per_s(prob, 50, iters_, cand)
                print(
                    f"| {name} | {m} | {'dense' if cand == 0 else f'{cand} candidates'} "
                    f"| {sps:.3g} | {per * 1e3:.1f} |",
                    flush=True,
                )
    try:
        import numpy

        if not hasattr(numpy, "int"):
            numpy.int = int  # scikit-opt 0.6.6 uses the removed alias
        from sko.ACA import ACA_TSP
    except ImportError:
        print("\nscikit-opt not installed (pip install scikit-opt==0.6.6): skipped")
        return
    print()
    print("| instance | scikit-opt ACA_TSP ant-steps/s | ms / iteration |")
    print("|---|---|---|")
    for name, iters in (("eil51", 20), ("pr1002", 2)):
        inst = sj.load_tsplib(name)
        d = inst.dist
        aca = ACA_TSP(
            func=lambda r, d=d: d[r, np.roll(r, -1)].sum(),
            n_dim=inst.n,
            size_pop=50,
            max_iter=iters,
            distance_matrix=d,
        )
        t = time.perf_counter()
        aca.run()
        dt = time.perf_counter() - t
        print(f"| {name} | {50 * inst.n * iters / dt:.3g} | {dt / iters * 1e3:.1f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=["quality", "speed"])
    ap.add_argument("--iters", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--instances", default="")
    ap.add_argument("--partition", default="angle")
    args = ap.parse_args()
    quality(args) if args.part == "quality" else speed(args)


if __name__ == "__main__":
    main()
