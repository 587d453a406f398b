"""Every registered baseline (and SINE) at the paper's settings on its TSPLIB instances.

Usage:
  python benchmarks/baselines_bench.py run [--iters 200 --seeds 3 --instances eil51,st70
      --robots 2,4,8 --algorithms sine,aco,... --csv benchmarks/baselines_results.csv]
  python benchmarks/baselines_bench.py report [--csv ...]

run: free cycles with ⌊n/m⌋..⌈n/m⌉ targets per robot (``Problem.balanced``), 50 ants,
α = 1, β = 2, ρ = 0.1 (each algorithm's registry defaults otherwise: see docs/baselines.md),
the angle partition for every algorithm. Metric by metric, as in benchmarks/sine_paper.py:
the mean total of the λ = 1 runs and the mean max of the λ = 0 runs, ``--seeds`` seeds each,
all in one ``solve_batch`` call per (instance, m, algorithm). Each finished cell is appended to
the CSV at once, so an interrupted run resumes where it stopped (cells already in the CSV are
skipped).
report: Markdown tables (ours vs the paper, per metric) and the Friedman ranks over the
measured cells, ours next to the paper's own numbers on the same cells.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, paper_table

import sine_jax as sj
from sine_jax.solver import prepare, solve_batch

INSTANCES = ["eil51", "berlin52", "st70", "rat99", "d198", "lin318", "pcb442"]
ALGOS = ["sine", "aco", "ar-aco", "dl-aco", "ie-aco", "smooth-aco", "mmas", "acs", "ga", "sa"]
# The paper's names and its Friedman table live in one place: experiments/paper.py.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.paper import PAPER_FRIEDMAN as _FRIEDMAN  # noqa: E402
from experiments.paper import PAPER_NAMES as PAPER_NAME  # noqa: E402

#: the paper's Friedman "Overall" ranks by registry name, total and max metric
PAPER_FRIEDMAN = {
    metric: {a: _FRIEDMAN[metric][name]["all"] for a, name in PAPER_NAME.items()}
    for metric in ("total", "max")
}
FIELDS = ["instance", "m", "algorithm", "iters", "seeds", "total", "total_std", "max", "max_std", "seconds"]
DEFAULT_CSV = Path(__file__).resolve().parent / "baselines_results.csv"


def _done(path: Path) -> set:
    if not path.exists():
        return set()
    with open(path) as f:
        return {
            (r["instance"], int(r["m"]), r["algorithm"], int(r["iters"]), int(r["seeds"]))
            for r in csv.DictReader(f)
        }


def run(args) -> None:
    path = Path(args.csv)
    done = _done(path)
    new = not path.exists()
    names = args.instances.split(",")
    robots = [int(x) for x in args.robots.split(",")]
    algos = args.algorithms.split(",")
    print(
        f"# baselines — {machine()}; {args.iters} iterations × 50 ants, {args.seeds} seeds, "
        f"{time.strftime('%Y-%m-%d')}"
    )
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        if new:
            w.writeheader()
        for name in names:
            inst = sj.load_tsplib(name)
            for m in robots:
                jax.clear_caches()  # stay under the kernel memory-map limit in long runs (XLA CPU JIT)
                prob = sj.Problem.balanced(inst, m)
                preps = {}
                for algo in algos:
                    if (name, m, algo, args.iters, args.seeds) in done:
                        continue
                    greedy = sj.ALGORITHMS[algo].greedy
                    if greedy not in preps:
                        preps[greedy] = prepare(prob, 50, "angle", greedy=greedy)
                    t0 = time.perf_counter()
                    res = solve_batch(
                        prob, algo, seeds=range(args.seeds), lams=[1.0, 0.0], n_ants=50,
                        n_iters=args.iters, prepared=preps[greedy],
                    )  # fmt: skip
                    dt = time.perf_counter() - t0
                    tot = [r.total for r in res if r.params["lam"] == 1.0]
                    mx = [r.max for r in res if r.params["lam"] == 0.0]
                    for r in res:
                        sj.validate(prob, r.routes)
                    row = dict(
                        instance=name, m=m, algorithm=algo, iters=args.iters, seeds=args.seeds,
                        total=np.mean(tot), total_std=np.std(tot), max=np.mean(mx), max_std=np.std(mx),
                        seconds=round(dt, 1),
                    )  # fmt: skip
                    w.writerow(row)
                    f.flush()
                    print(
                        f"{name} m={m} {algo}: total {row['total']:.5g}  max {row['max']:.5g}  ({dt:.0f}s)",
                        flush=True,
                    )


def _load(path: Path, iters: int | None, seeds: int | None) -> dict:
    out = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            if (iters and int(r["iters"]) != iters) or (seeds and int(r["seeds"]) != seeds):
                continue
            out[(r["instance"], int(r["m"]), r["algorithm"])] = r
    return out


def report(args) -> None:
    from sine_jax.stats import friedman

    data = _load(Path(args.csv), args.iters, args.seeds)
    paper = paper_table()
    algos = [a for a in ALGOS if any(k[2] == a for k in data)]
    cells = sorted(
        {(k[0], k[1]) for k in data}, key=lambda c: (INSTANCES.index(c[0]) if c[0] in INSTANCES else 99, c[1])
    )
    for metric in ("total", "max"):
        print(
            f"\n**Mean {metric}** ({'λ = 1' if metric == 'total' else 'λ = 0'} runs); paper in parentheses\n"
        )
        print("| instance | m | " + " | ".join(algos) + " |")
        print("|---|---|" + "---|" * len(algos))
        for c in cells:
            vals = []
            for a in algos:
                r = data.get((c[0], c[1], a))
                s = "—" if r is None else f"{float(r[metric]):.4g}"
                p = paper.get((c[0], c[1], metric, PAPER_NAME.get(a, "")))
                if p is not None:
                    s += f" ({p[0]:.4g})"
                vals.append(s)
            print(f"| {c[0]} | {c[1]} | " + " | ".join(vals) + " |")
    # Friedman ranks over the cells where all six paper algorithms were measured, ours next to
    # the paper's own means on the same cells and the paper's published overall ranks.
    six = [a for a in PAPER_NAME if a in algos]
    ranks = {}
    for metric in ("total", "max"):
        ours, theirs = [], []
        for c in cells:
            ours.append(
                [float(data[(c[0], c[1], a)][metric]) if (c[0], c[1], a) in data else np.nan for a in six]
            )
            theirs.append([paper.get((c[0], c[1], metric, PAPER_NAME[a]), (np.nan,))[0] for a in six])
        ranks[metric] = (friedman(np.array(ours), six), friedman(np.array(theirs), six))
    n_t = ranks["total"][0].n_blocks
    print(f"\n**Friedman average ranks of the paper's six methods (lower is better; {n_t} cells)**\n")
    print("| algorithm | total: ours | total: paper, same cells | total: paper, published "
          "| max: ours | max: paper, same cells | max: paper, published |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for i, a in enumerate(six):
        (ot, tt), (om, tm) = ranks["total"], ranks["max"]
        print(
            f"| {PAPER_NAME[a]} | {ot.avg_ranks[i]:.2f} | {tt.avg_ranks[i]:.2f} "
            f"| {PAPER_FRIEDMAN['total'][a]:.2f} "
            f"| {om.avg_ranks[i]:.2f} | {tm.avg_ranks[i]:.2f} | {PAPER_FRIEDMAN['max'][a]:.2f} |"
        )
    for metric in ("total", "max"):
        fo, ft = ranks[metric]
        order_o = " < ".join(PAPER_NAME[six[i]] for i in np.argsort(fo.avg_ranks, kind="stable"))
        order_t = " < ".join(PAPER_NAME[six[i]] for i in np.argsort(ft.avg_ranks, kind="stable"))
        print(f"\n{metric}: ours {order_o}; paper on the same cells {order_t}")
    print()
    if len(algos) > len(six):
        print("**Friedman average ranks, all measured algorithms (ours only)**\n")
        for metric in ("total", "max"):
            rows = [
                [float(data[(c[0], c[1], a)][metric]) if (c[0], c[1], a) in data else np.nan for a in algos]
                for c in cells
            ]
            fr = friedman(np.array(rows), algos)
            ranked = sorted(zip(algos, fr.avg_ranks), key=lambda x: x[1])
            print(f"- {metric} ({fr.n_blocks} cells): " + ", ".join(f"{a} {r:.2f}" for a, r in ranked))
        secs = {a: sum(float(r["seconds"]) for k, r in data.items() if k[2] == a) for a in algos}
        print(
            "\nWall seconds per algorithm (all cells, compile included): "
            + ", ".join(f"{a} {s:.0f}" for a, s in secs.items())
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--iters", type=int, default=200)
    r.add_argument("--seeds", type=int, default=3)
    r.add_argument("--instances", default=",".join(INSTANCES))
    r.add_argument("--robots", default="2,4,8")
    r.add_argument("--algorithms", default=",".join(ALGOS))
    r.add_argument("--csv", default=str(DEFAULT_CSV))
    p = sub.add_parser("report")
    p.add_argument("--csv", default=str(DEFAULT_CSV))
    p.add_argument("--iters", type=int, default=None)
    p.add_argument("--seeds", type=int, default=None)
    args = ap.parse_args()
    run(args) if args.cmd == "run" else report(args)


if __name__ == "__main__":
    main()
