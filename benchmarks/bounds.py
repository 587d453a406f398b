"""Which of the paper's values can any solution reach at all?

For every paper cell (up to ``sine_jax.bounds.MAX_SPARSE_TARGETS`` targets) — free cycles,
⌊n/m⌋..⌈n/m⌉ targets per robot — prints the LP lower bound on the total route length
(``sine_jax.bounds.lower_bound``: degree-2 LP with cutting planes for every target set whose size
cannot be a union of whole routes; above 100 targets over nearest-neighbour edges with the other
pairs priced in), the bound it implies on the max (total / m), and whether the
paper's SINE mean lies below them, i.e. is unreachable by any solution under these bounds; for
the cells with ≥ 198 targets also whether 0.9 × the paper's mean (the second paper-setting target) is.
``--exact eil51:2,...`` also solves those cells to optimality (mixed-integer, small cells only).

Usage:
  python benchmarks/bounds.py [--instances eil51,st70 --teams 2,4,8 --rounding exact|tsplib --exact eil51:2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, paper_instances, paper_table

import sine_jax as sj
from sine_jax.bounds import MAX_SPARSE_TARGETS, lower_bound


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", default="")
    ap.add_argument("--teams", default="2,4,8")
    ap.add_argument("--rounding", choices=["exact", "tsplib"], default="exact")
    ap.add_argument("--exact", default="", help="cells to solve to optimality, e.g. eil51:2,berlin52:2")
    ap.add_argument(
        "--time", type=float, default=600.0, help="seconds per cell (a stopped LP still gives a bound)"
    )
    args = ap.parse_args()
    table = paper_table()
    names = args.instances.split(",") if args.instances else paper_instances()
    exact = {(s.split(":")[0], int(s.split(":")[1])) for s in args.exact.split(",") if s}
    print(
        f"# lower bounds in the paper's setting — {machine()}; distances {args.rounding}; "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
    )
    print()
    print(
        "| instance | m | bound on total | paper total | paper total reachable "
        "| bound on max | paper max | paper max reachable | 0.9 × paper on both reachable | s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    below_t = below_m = cells = no90 = big = 0
    for name in names:
        inst = sj.load_tsplib(name, rounding=args.rounding)
        if inst.n > MAX_SPARSE_TARGETS:
            continue
        for m in [int(x) for x in args.teams.split(",")]:
            prob = sj.Problem.balanced(inst, m)
            b = lower_bound(prob, exact=(name, m) in exact, time_limit=args.time)
            pt = table[(name, m, "total", "SINE")][0]
            pm = table[(name, m, "max", "SINE")][0]
            cells += 1
            below_t += pt < b.value
            below_m += pm < b.max_bound(m)
            tag = " (optimum)" if b.optimal else ""
            if prob.n_targets >= 198:
                big += 1
                ok90 = 0.9 * pt >= b.value and 0.9 * pm >= b.max_bound(m)
                no90 += not ok90
                r90 = "yes" if ok90 else "**no**"
            else:
                r90 = "–"
            print(
                f"| {name} | {m} | {b.value:.2f}{tag} | {pt:.4g} | {'**no**' if pt < b.value else 'yes'} "
                f"| {b.max_bound(m):.2f} | {pm:.4g} | {'**no**' if pm < b.max_bound(m) else 'yes'} "
                f"| {r90} | {b.seconds:.1f} |",
                flush=True,
            )
    print()
    print(
        "paper values below the bound (unreachable by any solution): "
        f"total {below_t}/{cells}, max {below_m}/{cells}"
    )
    print(f"cells with ≥ 198 targets where 0.9 × the paper on both metrics is unreachable: {no90}/{big}")


if __name__ == "__main__":
    main()
