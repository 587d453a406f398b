"""Quality of ``sine+``: the paper's setting, standard min-max mTSP, λ-fronts.

Usage:
  python benchmarks/quality.py paper  [--instances eil51,st70 --teams 2,4 --seeds 0,1 --iters 100 --ils 100]
  python benchmarks/quality.py minmax [--time 20]     # vs best known and OR-Tools, same wall time
  python benchmarks/quality.py minsum [--time 30]     # bounded min-sum vs mTSPLib values
  python benchmarks/quality.py front  [--instance pr1002 --robots 4 --out benchmarks/front.png]
  python benchmarks/quality.py replot [--instance pr1002 --robots 4 --out benchmarks/front.png]  \
# from its CSV

paper: free cycles, ⌊n/m⌋..⌈n/m⌉ targets per robot, m ∈ {2, 4, 8}; metric by metric, as the
paper reports them: the best total on our λ-front (λ ∈ {0, 0.5, 1}) against the paper's SINE
mean total, and the best max against its mean max; also whether one of our solutions beats a
self-consistent paper point (max ≥ total/m) on both metrics at once.
minmax: single depot = node 1 of the TSPLIB file, real-valued distances, every robot ≥ 1
target, λ = 0, against published best-known values (mTSPLib) and OR-Tools' routing solver
(guided local search, SetGlobalSpanCostCoefficient) given the same wall time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import commit, machine, paper_instances, paper_table

import sine_jax as sj

BEST_MINMAX = {
    ("eil51", 2): 222.73,
    ("eil51", 3): 159.57,
    ("eil51", 5): 118.13,
    ("eil51", 7): 112.07,
    ("berlin52", 2): 4110.21,
    ("berlin52", 3): 3069.59,
    ("berlin52", 5): 2440.92,
    ("berlin52", 7): 2440.92,
    ("eil76", 2): 280.85,
    ("eil76", 3): 196.02,
    ("eil76", 5): 144.58,
    ("eil76", 7): 127.56,
    ("rat99", 2): 728.71,
    ("rat99", 3): 517.72,
    ("rat99", 5): 451.69,
    ("rat99", 7): 437.26,
}


#: mTSPLib bounded min-sum values (depot = node 1, every robot between lo and hi targets).
BEST_MINSUM = {
    ("eil51", 2, 23, 27): 442.32,
    ("eil76", 3, 21, 30): 579.30,
    ("rat99", 5, 13, 30): 1803.61,
}


def _plus(prob, lams, args, seed=0):
    return sj.solve_batch(
        prob,
        "sine+",
        seeds=[seed],
        lams=lams,
        n_ants=args.ants,
        n_iters=args.iters,
        time_limit=args.time,
        ils_steps=args.ils,
        partition=args.partition,
    )


def paper(args) -> None:
    table = paper_table()
    names = args.instances.split(",") if args.instances else paper_instances()
    seeds = [int(x) for x in args.seeds.split(",")]
    print(
        f"# sine+ in the paper's setting — {machine()}; commit {commit()}; {args.iters} colony iterations × "
        f"{args.ants} ants + {args.ils} ILS rounds, λ ∈ {{0, 0.5, 1}} in one batch, time limit {args.time} s "
        f"per cell, distances {args.rounding}, partition {args.partition}, seeds {args.seeds}, "
        f"{time.strftime('%Y-%m-%d')}"
    )
    print()
    print(
        "| instance | m | seed | best total | paper total | ratio | best max | paper max | ratio "
        "| one solution beats paper on both | s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []  # (seed, n_targets, total ratio, max ratio)
    for name in names:
        inst = sj.load_tsplib(name, rounding=args.rounding)
        for m in [int(x) for x in args.teams.split(",")]:
            prob = sj.Problem.balanced(inst, m)
            for seed in seeds:
                t0 = time.perf_counter()
                res = _plus(prob, [0.0, 0.5, 1.0], args, seed)
                dt = time.perf_counter() - t0
                bt = min(r.total for r in res)
                bm = min(r.max for r in res)
                pt = table.get((name, m, "total", "SINE"), (np.nan,))[0]
                pm = table.get((name, m, "max", "SINE"), (np.nan,))[0]
                consistent = pm >= pt / m and pm <= pt
                both = any(r.total <= pt and r.max <= pm for r in res) if consistent else None
                jax.clear_caches()  # keeps a long run under the kernel's memory-map limit (XLA CPU JIT)
                rows.append((seed, prob.n_targets, bt / pt, bm / pm))
                flag = "n/a (paper point inconsistent)" if both is None else ("yes" if both else "no")
                print(
                    f"| {name} | {m} | {seed} | {bt:.5g} | {pt:.4g} | {bt / pt:.3f} "
                    f"| {bm:.5g} | {pm:.4g} | {bm / pm:.3f} | {flag} | {dt:.0f} |",
                    flush=True,
                )
    print()
    for seed in seeds:
        mine = [r for r in rows if r[0] == seed]
        t = np.array([r[2] for r in mine])
        mx = np.array([r[3] for r in mine])
        big = np.array([r[1] >= 198 for r in mine])
        print(
            f"seed {seed}: cells at or below the paper: total {int((t <= 1).sum())}/{t.size}, "
            f"max {int((mx <= 1).sum())}/{mx.size}; cells with ≥198 targets at ≤ 0.9 × paper on both: "
            f"{int(((t <= 0.9) & (mx <= 0.9) & big).sum())}/{int(big.sum())}; "
            f"median ratio: total {np.median(t):.3f}, max {np.median(mx):.3f}"
        )


def _ortools_minmax(inst, m, seconds):
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    D = np.rint(inst.dist * 1000).astype(np.int64)  # OR-Tools needs integers: millimetre scale
    mgr = pywrapcp.RoutingIndexManager(inst.n, m, 0)
    rt = pywrapcp.RoutingModel(mgr)
    cb = rt.RegisterTransitCallback(lambda i, j: int(D[mgr.IndexToNode(i), mgr.IndexToNode(j)]))
    rt.SetArcCostEvaluatorOfAllVehicles(cb)
    rt.AddDimension(cb, 0, int(D.sum()), True, "dist")
    rt.GetDimensionOrDie("dist").SetGlobalSpanCostCoefficient(100)
    for v in range(m):  # every robot visits at least one target
        rt.solver().Add(rt.NextVar(rt.Start(v)) != rt.End(v))
    p = pywrapcp.DefaultRoutingSearchParameters()
    p.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    p.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    p.time_limit.FromSeconds(int(seconds))
    sol = rt.SolveWithParameters(p)
    routes = []
    for v in range(m):
        i, r = rt.Start(v), []
        i = sol.Value(rt.NextVar(i))
        while not rt.IsEnd(i):
            r.append(mgr.IndexToNode(i))
            i = sol.Value(rt.NextVar(i))
        routes.append(np.array(r))
    return routes


def _plus_until(prob, lam, args, T):
    """sine+ for one λ until the wall time T (compilation included); ``(best result, seconds)``.
    With ``--defaults``: ``sj.solve(prob, "sine+", lam=λ, time_limit=T)`` and nothing else."""
    t0 = time.perf_counter()
    if args.defaults:
        return sj.solve(prob, "sine+", lam=lam, time_limit=T), time.perf_counter() - t0
    res = sj.solve_batch(
        prob,
        "sine+",
        seeds=[0],
        lams=[lam],
        n_ants=args.ants,
        n_iters=args.iters,
        time_limit=T,
        ils_steps=10**6,
        partition=args.partition,
    )
    key = (lambda r: r.total) if lam == 1.0 else (lambda r: r.max)
    return min(res, key=key), time.perf_counter() - t0


def minmax(args) -> None:
    T = args.time or 30.0
    how = (
        "sine+ with defaults (solve(prob, 'sine+', lam=0, time_limit=T))"
        if args.defaults
        else f"sine+ ({args.iters} colony iterations × {args.ants} ants, then ILS until T; compilation "
        f"counts against T, partition {args.partition})"
    )
    print(
        f"# Single-depot min-max mTSP — {machine()}; "
        f"the same wall time T = {T:.0f} s for each solver and cell: "
        f"{how}{'' if args.no_peers else ' and OR-Tools GLS'}; {time.strftime('%Y-%m-%d')}"
    )
    print()
    print("| instance | m | best known | sine+ | gap % | OR-Tools | gap % | sine+ s |")
    print("|---|---|---|---|---|---|---|---|")
    gaps, wins = [], 0
    for (name, m), best in BEST_MINMAX.items():
        inst = sj.load_tsplib(name)
        prob = sj.Problem(inst, m, depots=0)
        r, dt = _plus_until(prob, 0.0, args, T)
        ours = r.max
        try:
            ort = np.nan if args.no_peers else sj.evaluate(prob, _ortools_minmax(inst, m, T)).max
        except Exception as e:
            print(f"OR-Tools failed on {name} m={m}: {e}", file=sys.stderr)
            ort = np.nan
        gaps.append(100 * (ours / best - 1))
        wins += int(ours < ort)
        if args.save:  # the routes, so that a value below the best known can be checked
            Path(args.save).mkdir(parents=True, exist_ok=True)
            sj.write_solution_json(Path(args.save) / f"{name}_m{m}_minmax.json", prob, r.routes, lam=0.0)
        print(
            f"| {name} | {m} | {best} | {ours:.2f} | {100 * (ours / best - 1):.2f} | {ort:.2f} | "
            f"{100 * (ort / best - 1):.2f} | {dt:.0f} |",
            flush=True,
        )
    print()
    print(
        f"mean gap {np.mean(gaps):.2f} %, worst {np.max(gaps):.2f} %"
        + ("" if args.no_peers else f"; sine+ better than OR-Tools in {wins}/{len(gaps)} cells")
    )


def minsum(args) -> None:
    T = args.time or 30.0
    print(
        f"# Bounded single-depot min-sum mTSP (mTSPLib) — {machine()}; sine+ at λ = 1, {args.iters} colony "
        f"iterations × {args.ants} ants then ILS until T = {T:.0f} s (compilation counts against T), "
        f"seed 0, partition {args.partition}; {time.strftime('%Y-%m-%d')}"
    )
    print()
    print("| instance | m | targets per robot | best known | sine+ total | gap % | sizes | s |")
    print("|---|---|---|---|---|---|---|---|")
    gaps = []
    for (name, m, lo, hi), best in BEST_MINSUM.items():
        prob = sj.Problem(sj.load_tsplib(name), m, depots=0, min_targets=lo, max_targets=hi)
        r, dt = _plus_until(prob, 1.0, args, T)
        ev = sj.evaluate(prob, r.routes)  # validates the bounds too
        sizes = sorted(len(x) for x in r.routes)
        gaps.append(100 * (ev.total / best - 1))
        print(
            f"| {name} | {m} | [{lo}, {hi}] | {best} | {ev.total:.2f} | {gaps[-1]:.2f} "
            f"| {sizes} | {dt:.0f} |",
            flush=True,
        )
    print()
    print(f"mean gap {np.mean(gaps):.2f} %")


def front(args) -> None:
    inst = sj.load_tsplib(args.instance)
    prob = sj.Problem(inst, args.robots)
    lams = [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0]
    t0 = time.perf_counter()
    pts = sj.pareto(
        prob,
        "sine+",
        lams=lams,
        seed=0,
        all_points=True,
        n_ants=args.ants,
        n_iters=args.iters,
        ils_steps=args.ils,
        time_limit=args.time,
    )
    dt = time.perf_counter() - t0
    from sine_jax.pareto import non_dominated

    nd = non_dominated(pts)
    print(
        f"# λ-front of sine+ on {args.instance}, {args.robots} robots (free cycles, no bounds) "
        f"— {machine()}; "
        f"{args.iters} it × {args.ants} ants + {args.ils} ILS, {len(lams)} λ in one batch, {dt:.0f} s"
    )
    print()
    print("| λ | total | max | on front |")
    print("|---|---|---|---|")
    rows = []
    for p in pts:
        on = any((p.lam, p.total, p.max) == (q.lam, q.total, q.max) for q in nd)
        rows.append((float(p.lam), float(p.total), float(p.max), on))
        print(f"| {p.lam} | {p.total:.6g} | {p.max:.6g} | {'yes' if on else 'no'} |")
    csv = Path(args.out).with_suffix(".csv")
    with open(csv, "w") as f:
        f.write("lam,total,max,on_front\n")
        for r in rows:
            f.write(f"{r[0]},{r[1]:.6f},{r[2]:.6f},{int(r[3])}\n")
    _plot_front(rows, f"sine+ λ-front, {args.instance}, m = {args.robots}", args.out)
    print(f"\npoints: {csv}\nplot: {args.out}")


def _plot_front(rows, title, out) -> None:
    """Front (joined, λ written beside each point) and the dominated runs (grey)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sine_jax.plotting import plot_pareto

    pt = lambda r: {"total": r[1], "max": r[2], "lam": r[0]}  # noqa: E731
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    plot_pareto(
        [pt(r) for r in rows if r[3]], ax=ax, dominated=[pt(r) for r in rows if not r[3]], title=title
    )
    fig.savefig(out, dpi=120, bbox_inches="tight")


def replot(args) -> None:
    """Redraw a front plot from the CSV that ``front`` wrote (``--out`` names the PNG)."""
    import csv

    csv_path = Path(args.out).with_suffix(".csv")
    with open(csv_path) as f:
        rows = [
            (float(r["lam"]), float(r["total"]), float(r["max"]), r["on_front"] == "1")
            for r in csv.DictReader(f)
        ]
    _plot_front(rows, f"sine+ λ-front, {args.instance}, m = {args.robots}", args.out)
    print(f"plot: {args.out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=["paper", "minmax", "minsum", "front", "replot"])
    ap.add_argument("--instances", default="")
    ap.add_argument("--instance", default="pr1002")
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--teams", default="2,4,8", help="paper: team sizes to run (default 2,4,8)")
    ap.add_argument("--seeds", default="0", help="paper: seeds to run every cell with (default 0)")
    ap.add_argument("--iters", type=int, default=100)
    ap.add_argument("--ils", type=int, default=100)
    ap.add_argument("--ants", type=int, default=50)
    ap.add_argument("--time", type=float, default=None)
    ap.add_argument("--out", default="benchmarks/front_pr1002.png")
    ap.add_argument(
        "--partition",
        default="kmeans",
        help="sine+'s allocation: kmeans (its default), split, split-max, joint, angle, mst",
    )
    ap.add_argument(
        "--rounding",
        choices=["exact", "tsplib"],
        default="exact",
        help="paper: real-valued or TSPLIB integer distances",
    )
    ap.add_argument("--save", default=None, help="minmax: write each sine+ solution as JSON into this folder")
    ap.add_argument("--defaults", action="store_true", help="minmax: sine+ with nothing but λ and time_limit")
    ap.add_argument("--no-peers", action="store_true", help="minmax: skip OR-Tools")
    args = ap.parse_args()
    {"paper": paper, "minmax": minmax, "minsum": minsum, "front": front, "replot": replot}[args.part](args)


if __name__ == "__main__":
    main()
