"""``sine-jax replan``: a saved solution re-solved after part of it was flown and the world
changed (:func:`sine_jax.replan`)."""

from __future__ import annotations

import math

import numpy as np

from .._text import text_table
from ..problem.instance import length_unit
from ..solution_io import _jsonable, _load, problem_fields
from ..solver.replan import replan
from .base import UsageError
from .outputs import fmt, write_json
from .problems import check_outputs, setup
from .saved import load_saved, solutions


def _state(path: str) -> dict:
    """The state file: a JSON object (its fields are checked by :func:`sine_jax.replan`)."""
    p, raw = _load(path)
    if not isinstance(raw, dict):
        raise UsageError(f"{p}: state: expected a JSON object with positions, done, failed, added, removed")
    return raw


def _num(x: float, scale: float) -> str:
    return "—" if not math.isfinite(x) else fmt(x / scale)


def run(args) -> int:
    """``sine-jax replan``: the problem a state leaves, solved warm from the saved routes; a
    table per robot (travelled, new length, change) and optional JSON."""
    check_outputs(args.json)
    state = _state(args.state)
    problem, rec = load_saved(args)
    sols = solutions(rec)
    if len(sols) != 1:
        raise UsageError(f"{args.solution}: holds {len(sols)} route sets; replan takes one (solve --json)")
    setup()
    rr = replan(problem, sols[0]["routes"], state, time_limit=args.time_limit, seed=args.seed)
    unit, scale = length_unit(problem.instance)
    u = f" ({unit})" if unit else ""
    rows = [
        [
            str(k),
            "failed" if not math.isfinite(rr.lengths[k]) else str(len(r)),
            _num(rr.remaining.travelled[k], scale),
            _num(rr.lengths[k], scale),
            _num(rr.delta_lengths[k], scale),
        ]
        for k, r in enumerate(rr.routes)
    ]
    print(f"{rr.problem!r}  from {args.solution}")
    print(text_table(rows, ["robot", "targets", f"flown{u}", f"length{u}", f"change{u}"]))
    if args.routes:
        for k, r in enumerate(rr.routes):
            print(f"robot {k}: {' '.join(str(int(t)) for t in r) or '(failed)'}")
    longest = float(np.nanmax(rr.lengths))
    print(
        f"{len(rr.moved)} target(s) moved between robots; longest route {fmt(longest / scale)}{u} "
        f"({fmt(rr.max_increase / scale)}{u} more than before); {rr.result.summary(unit, scale)}"
    )
    if args.json:
        write_json(args.json, _jsonable({**problem_fields(problem), **rr.record()}))
        print(f"wrote {args.json}")
    return 0
