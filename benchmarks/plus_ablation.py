"""Which part of sine+'s answer comes from where: the same cells, the same wall time, with
the colony phase on (the default: its share of the budget, ``sine_plus.colony_share`` — half, or
a tenth where the ILS's size bounds are soft) and off (one colony iteration, the ILS gets
the rest), seed 0; and with the population search after the colony instead of the ILS
(``search="hgs"``, HGS-style: crossover, Split, education, survivor selection). Every solution
is checked with ``sj.evaluate``.

    python benchmarks/plus_ablation.py [--time 30] [--cells lin318-3x,rat783-8s,...]

Cells: ``NAME-M`` + ``x`` (min-max, λ = 0, depot node 1, no bounds) or ``s`` (min-sum, λ = 1,
shared depot node 1, 1 … ⌈targets/m⌉ targets per robot).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._common import commit, machine  # noqa: E402

CELLS = "lin318-3x,rat783-5x,lin318-4s,rat783-8s,pr1002-4s"


def problem(cell: str):
    import sine_jax as sj

    name, rest = cell.rsplit("-", 1)
    m, kind = int(rest[:-1]), rest[-1]
    inst = sj.load_tsplib(name)
    if kind == "x":
        return sj.Problem(inst, m, depots=0), 0.0
    return sj.Problem(inst, m, depots=0, min_targets=1, max_targets=-(-(inst.n - 1) // m)), 1.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time", type=float, default=30.0)
    ap.add_argument("--cells", default=CELLS)
    args = ap.parse_args()
    import sine_jax as sj

    print(f"# sine+ ablation — T = {args.time:g} s, seed 0; {machine()}; commit {commit()}")
    print()
    print(
        "| cell | n | m | λ | J default | colony iterations | J colony off | ILS rounds | off / default "
        "| J hgs | generations | hgs / default |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for cell in args.cells.split(","):
        prob, lam = problem(cell)
        out = []
        full = sj.solver.DEFAULT_N_ITERS
        for n_iters, search in ((full, "ils"), (1, "ils"), (full, "hgs")):
            t = time.perf_counter()
            r = sj.solve(prob, "sine+", lam=lam, time_limit=args.time, n_iters=n_iters, seed=0, search=search)
            ev = sj.evaluate(prob, r.routes, lam=lam)
            rounds = len(r.history.get("ils_best" if search == "ils" else "pop_best", []))
            out.append((ev.objective, r.n_iters, rounds, time.perf_counter() - t))
        (j_on, it_on, _, _), (j_off, _, ils_off, _), (j_pop, _, gens, _) = out
        print(
            f"| {cell} | {prob.n} | {prob.n_robots} | {lam:g} | {j_on:.2f} | {it_on} | {j_off:.2f} | "
            f"{ils_off} | {j_off / j_on:.4f} | {j_pop:.2f} | {gens} | {j_pop / j_on:.4f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
