"""``sine-jax front``: the trade-off front in one time-limited search; a table, JSON (written
first), the explorer page and a plot."""

from __future__ import annotations

import math
import sys

from .. import _stop, plotting
from .._text import text_table
from ..algorithms import get
from ..front import front
from ..problem.instance import length_unit
from .base import UsageError, int_list
from .figures import use_agg
from .outputs import fmt, write_json
from .problems import check_needs, check_outputs, make_problem, read_instance, setup


def front_settings(args) -> list[int]:
    """Check ``front``'s search settings before any work; the seeds."""
    get(args.algorithm)  # unknown names fail here
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise UsageError(f"time-limit: must be a finite number of seconds > 0, got {args.time_limit}")
    if args.points < 2:
        raise UsageError(f"points: must be at least 2, got {args.points}")
    return int_list(args.seeds, "seeds")


def front_rows(points, scale: float) -> list[list[str]]:
    """The table's rows: each point's total, max, λ, ε, seed and source (lengths / ``scale``)."""

    def opt(x, div: float = 1.0) -> str:
        return "-" if x is None else fmt(float(x) / div)

    return [
        [
            str(i),
            fmt(p.total / scale),
            fmt(p.max / scale),
            opt(getattr(p, "lam", None)),
            opt(getattr(p, "eps", None), scale),
            str(getattr(p, "seed", "-")),
            str(getattr(p, "source", "") or "-"),
        ]
        for i, p in enumerate(points)
    ]


def run(args) -> int:
    """``sine-jax front``: the trade-off front in one time-limited search; a table, JSON, HTML, plot."""
    check_outputs(args.json, args.html, args.plot)
    inst = read_instance(args)
    check_needs(inst, args, (args.html, args.plot))
    seeds = front_settings(args)
    setup()
    problem = make_problem(args, inst)
    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    print(
        f"{problem!r}  algorithm={args.algorithm} method={args.method} points={args.points} "
        f"seeds={seeds} time-limit={args.time_limit:g} s",
        flush=True,
    )
    f = front(
        problem,
        time_limit=args.time_limit,
        points=args.points,
        method=args.method,
        seeds=seeds,
        algorithm=args.algorithm,
        progress=progress,
    )
    unit, scale = length_unit(problem.instance)
    u = f" ({unit})" if unit else ""
    print(
        text_table(
            front_rows(f, scale), ["point", f"total{u}", f"max{u}", "lam", f"eps{u}", "seed", "source"]
        )
    )
    runs, runtime = f.meta.get("runs"), f.meta.get("runtime")
    done = f"{len(f)} non-dominated" + (f" of {runs} runs" if runs is not None else "")
    print(done + (f" in {runtime:.1f} s" if isinstance(runtime, (int, float)) else ""))
    if f.meta.get("stop_reason") == "interrupted":
        print("interrupted: the front holds the best solutions found so far", file=sys.stderr)
    if args.json:  # the JSON first: the file every other output can be made from again
        write_json(args.json, f.to_dict())
        print(f"wrote {args.json}")
    if args.html and not _stop.hurried():
        f.write_html(args.html)
        print(f"wrote {args.html}")
    if args.plot and not _stop.hurried():
        use_agg()
        ax = f.plot(
            label=f"{args.algorithm} front", title=f"{problem.instance.name}, {problem.n_robots} robots"
        )
        plotting.savefig(ax, args.plot)
        print(f"wrote {args.plot}")
    return 0
