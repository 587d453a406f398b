"""``sine-jax pareto``: a batched λ-sweep; its non-dominated points as a table, JSON, a plot."""

from __future__ import annotations

import sys

import numpy as np

from .. import plotting
from .._text import text_table
from ..pareto import non_dominated, pareto
from ..solution_io import front_dict
from .base import UsageError, int_list
from .figures import use_agg
from .options import check_algorithm_settings, run_kwargs
from .outputs import fmt, write_json
from .problems import check_needs, check_outputs, make_problem, read_instance, setup


def parse_lams(text: str) -> list[float]:
    """``"0,0.5,1"`` or ``"0:1:5"`` (start:stop:count, inclusive) → λ values in ``[0, 1]``."""
    try:
        if ":" in text:
            a, b, c = text.split(":")
            count = int(c)
            if count < 1:
                raise ValueError
            vals = [float(v) for v in np.linspace(float(a), float(b), count)]
        else:
            vals = [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise UsageError(
            f"lams: expected comma-separated numbers or start:stop:count, got {text!r}"
        ) from None
    if not vals:
        raise UsageError(f"lams: expected at least one value, got {text!r}")
    for v in vals:
        if not 0.0 <= v <= 1.0:
            raise UsageError(f"lams: every λ must lie in [0, 1], got {v!r}")
    return vals


def run(args) -> int:
    """``sine-jax pareto``: a batched λ-sweep, its non-dominated points as a table / JSON / plot."""
    check_outputs(args.json, args.plot)
    inst = read_instance(args)
    check_needs(inst, args)
    setup()
    lams = parse_lams(args.lams)
    seeds = int_list(args.seeds, "seeds") if args.seeds else None
    kw = run_kwargs(args)
    check_algorithm_settings(args.algorithm, {**kw, "lam": lams})
    problem = make_problem(args, inst)
    pts = pareto(problem, args.algorithm, lams=lams, seed=args.seed, seeds=seeds, all_points=True, **kw)
    front = non_dominated(pts)
    on = {id(p) for p in front}
    shown = sorted(pts, key=lambda p: (p.lam, p.seed)) if args.all else front
    rows = [
        [fmt(p.lam), str(p.seed), fmt(p.total), fmt(p.max), fmt(p.objective)]
        + (["*" if id(p) in on else ""] if args.all else [])
        for p in shown
    ]
    print(f"{problem!r}  algorithm={args.algorithm}  {len(pts)} runs, {len(front)} non-dominated")
    print(text_table(rows, ["lam", "seed", "total", "max", "J(lam)"] + (["front"] if args.all else [])))
    stop = {p.result.stop_reason for p in pts if p.result is not None}
    if "interrupted" in stop:
        print("interrupted: the front holds the best solutions found so far", file=sys.stderr)
    if args.json:
        write_json(args.json, front_dict(problem, args.algorithm, front, pts))
        print(f"wrote {args.json}")
    if args.plot:
        use_agg()
        ax = plotting.plot_pareto(
            front,
            label=f"{args.algorithm} front",
            title=f"{problem.instance.name}, {problem.n_robots} robots",
            dominated=[p for p in pts if id(p) not in on] if args.all else None,
        )
        plotting.savefig(ax, args.plot)
        print(f"wrote {args.plot}")
    return 0
