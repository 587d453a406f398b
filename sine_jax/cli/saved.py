"""A saved JSON file (of ``solve``, ``compare``, ``front`` or ``pareto --json``) read back for
``evaluate`` and ``plot``: the problem it was solved on and its route sets."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from .. import _stop
from ..problem import Problem, resolve_instance
from ..solution_io import FRONT2_FORMAT, INFO_FORMAT, _load, problem_constraints, read_json
from .base import UsageError
from .problems import check_needs, setup, terrain_instance


def load_saved(args, plots: Sequence[str | None] = ()) -> tuple[Problem, dict]:
    """The problem a saved JSON file was solved on (rebuilt from its recorded instance source,
    or ``--instance``; the geometry hash must match) and the file's record, checked against it;
    what ``plots`` need is checked (:func:`~sine_jax.cli.problems.check_needs`) before a
    recorded terrain is rebuilt."""
    path, raw = _load(args.solution)
    if not isinstance(raw, dict) or not isinstance(raw.get("instance"), dict):
        raise UsageError(f"{path}: instance: not a solution, compare, front or pareto file of sine-jax")
    if raw.get("format") == INFO_FORMAT:
        raise UsageError(f"{path}: format: an info summary holds no routes")
    inst_rec = raw["instance"]
    source = args.instance or inst_rec.get("source") or inst_rec.get("name")
    try:
        inst = resolve_instance(
            source,
            rounding=inst_rec.get("rounding", "exact"),
            format=args.format,
            ignore_columns=args.ignore_columns,
        )
    except (ValueError, OSError) as e:
        raise UsageError(f"instance: cannot read {source!r} ({e}); give it with --instance") from None
    recorded = inst_rec.get("terrain")
    check_needs(inst, args, plots, str(recorded.get("kind")) if isinstance(recorded, dict) else None)
    if isinstance(recorded, dict):
        setup()
        inst = _stop.call(terrain_instance, inst, recorded)
    dep = raw.get("depots")
    ends, limit = raw.get("ends", "start"), raw.get("max_length")
    max_length: Any = None if limit is None else [math.inf if v is None else v for v in limit]
    try:
        fleet = problem_constraints(raw)
    except ValueError as e:
        raise UsageError(f"{path}: {e}") from None
    problem = Problem(
        inst,
        raw.get("n_robots", 1),
        tuple(dep) if isinstance(dep, list) else dep,
        min_targets=raw.get("min_targets"),
        max_targets=raw.get("max_targets"),
        ends=tuple(ends) if isinstance(ends, list) else ends,
        speeds=raw.get("speeds"),
        max_length=max_length,
        **fleet,
    )
    return problem, read_json(path, problem)


def solutions(rec: dict) -> list[dict]:
    """The route sets of a read file: one for a solution, every run of a compare / pareto file,
    every point of a front file (``sine_jax.front/2``)."""
    if rec.get("format") == FRONT2_FORMAT:
        return list(rec["points"])
    return [rec] if "routes" in rec else list(rec["runs"])


def recorded(sol: dict, rec: dict, key: str, default: Any = None) -> Any:
    """A route set's ``key``, else the file's (or its ``meta``'s), else ``default``; ``None``
    counts as absent (a front point's ``lam`` is ``null`` when an ε-bound found it)."""
    meta = rec["meta"] if isinstance(rec.get("meta"), dict) else {}
    for v in (sol.get(key), rec.get(key), meta.get(key)):
        if v is not None:
            return v
    return default
