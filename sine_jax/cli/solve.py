"""``sine-jax solve``: one problem, one algorithm; a summary, per-robot lengths, optional
JSON, TSPLIB tours and route files."""

from __future__ import annotations

import sys

from .. import _stop
from .._text import text_table
from ..problem.instance import length_unit
from ..solution_io import write_tours
from ..solver import solve
from .options import check_algorithm_settings, run_kwargs
from .outputs import fmt, result_record, route_outputs, route_text, write_json, write_route_outputs
from .problems import check_needs, check_outputs, make_problem, read_instance, setup


def run(args) -> int:
    """``sine-jax solve``: one run; summary, per-robot lengths, optional JSON / tours / plot."""
    check_outputs(args.json, *route_outputs(args), dirs=(args.tour_dir,))
    inst = read_instance(args)
    check_needs(inst, args, route_outputs(args))
    setup()
    kw = run_kwargs(args)
    check_algorithm_settings(args.algorithm, kw)
    problem = make_problem(args, inst)
    if not args.quiet:
        print(
            f"{problem!r}  algorithm={args.algorithm} seed={args.seed} ants={args.ants} "
            f"iters={kw['n_iters']}",
            flush=True,
        )
    res = solve(problem, args.algorithm, seed=args.seed, patience=args.patience, **kw)
    unit, scale = length_unit(problem.instance)
    if not args.quiet:
        rows = [[str(k), str(len(r)), fmt(float(res.lengths[k]) / scale)] for k, r in enumerate(res.routes)]
        print(text_table(rows, ["robot", "targets", f"length ({unit})" if unit else "length"]))
    if args.routes:
        for k, r in enumerate(res.routes):
            print(f"robot {k}: {route_text(problem, k, r)}")
    print(res.summary(unit, scale))
    if res.stop_reason == "interrupted":
        print("interrupted: keeping the best solution found so far", file=sys.stderr)
    if args.json:
        write_json(args.json, result_record(problem, res))
        print(f"wrote {args.json}")
    if args.tour_dir and not _stop.hurried():
        paths = write_tours(args.tour_dir, problem, res.routes)
        print(f"wrote {len(paths)} tour files to {args.tour_dir}")
    write_route_outputs(problem, res, args)
    return 0
