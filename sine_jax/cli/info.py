"""``sine-jax info``: an instance summary (and the m-robot problem with ``--robots``), or the
registered algorithms."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .. import _stop, priors
from .._text import text_table
from ..algorithms import ALGORITHMS
from ..bounds import lower_bound
from ..problem import Instance, Problem, resolve_instance
from ..problem.instance import is_latlon
from ..solution_io import INFO_FORMAT, _jsonable
from .base import UsageError
from .outputs import fmt, short, write_json
from .problems import check_outputs, make_problem, setup

#: ``info`` computes the Christofides tour only up to this many nodes (the matching is the cost).
INFO_CHRISTOFIDES_MAX = 5000


def _instance_info(inst: Instance) -> dict[str, Any]:
    """Name, size, metric, rounding, comment and bounding box."""
    info: dict[str, Any] = {"name": inst.name, "n": inst.n, "metric": inst.metric, "rounding": inst.rounding}
    if inst.meta.get("comment") or inst.meta.get("COMMENT"):
        info["comment"] = inst.meta.get("comment") or inst.meta.get("COMMENT")
    if inst.coords is not None:
        lo, hi = inst.coords.min(0), inst.coords.max(0)
        ax_names = ("lat", "lon") if is_latlon(inst) else ("x", "y")
        info["bbox"] = {a: [float(lo[i]), float(hi[i])] for i, a in enumerate(ax_names)}
    return info


def _tours_info(problem: Problem, christofides: bool) -> dict[str, Any]:
    """The MST's weight and the Christofides tour's length, with the seconds each took."""
    t = time.perf_counter()
    tree = _stop.call(priors.mst, problem)
    info = {"mst_weight": float(tree.weight), "mst_seconds": round(time.perf_counter() - t, 3)}
    if christofides and problem.n <= INFO_CHRISTOFIDES_MAX:
        t = time.perf_counter()
        ch = _stop.call(priors.christofides, problem)
        info["christofides_length"] = float(ch.length)
        info["christofides_seconds"] = round(time.perf_counter() - t, 3)
    return info


def _team_info(problem: Problem, partition: str) -> dict[str, Any]:
    """The m-robot problem: team, mode, depots, targets, their bounds and partition sizes."""
    lo_b, hi_b = problem.bounds
    labels = _stop.call(priors.partition, problem, method=partition)
    return {
        "robots": problem.n_robots,
        "mode": problem.mode,
        "depots": problem.depots,
        "targets": problem.n_targets,
        "targets_per_robot": [int(lo_b.min()), int(hi_b.max())],
        f"partition_{partition}_sizes": np.bincount(labels[labels >= 0], minlength=problem.n_robots).tolist(),
    }


def _bound_info(problem: Problem, exact: bool) -> dict[str, Any]:
    """A proven lower bound on the total (or the optimum and its routes), and on the max."""
    b = _stop.call(lower_bound, problem, exact=exact)
    info: dict[str, Any] = {
        "total_lower_bound" if not b.optimal else "total_optimum": float(b.value),
        "max_lower_bound": float(b.max_bound(problem.n_robots)),
        "bound_seconds": round(b.seconds, 3),
    }
    if b.routes is not None:
        info["optimal_routes"] = [r.tolist() for r in b.routes]
    return info


def _print_info(info: dict[str, Any]) -> None:
    """One line per entry, the keys aligned."""
    width = max(len(k) for k in info)
    for k, v in info.items():
        if isinstance(v, float):
            v = fmt(v)
        elif k == "bbox":
            v = ", ".join(f"{a} [{fmt(b[0])}, {fmt(b[1])}]" for a, b in v.items())
        print(f"{k.ljust(width)}  {v}")


def run(args) -> int:
    """``sine-jax info``: instance summary (and the m-robot problem with ``--robots``)."""
    if args.algorithms:
        rows = [[name, spec.faithful, short(spec.doc)] for name, spec in ALGORITHMS.items()]
        print(text_table(rows, ["algorithm", "faithful", "description"], left=(0, 1, 2)))
        return 0
    if args.instance is None:
        raise UsageError("instance: INSTANCE is required (or use --algorithms)")
    if args.bound is not None and args.robots is None:  # before any work
        raise UsageError("bound: --bound needs --robots")
    check_outputs(args.json)
    inst = resolve_instance(args.instance, rounding=args.rounding)
    setup()
    info = _instance_info(inst)
    problem = make_problem(args, inst) if args.robots is not None else Problem(inst, 1)
    info.update(_tours_info(problem, not args.no_christofides))
    if args.robots is not None:
        info.update(_team_info(problem, args.partition))
    if args.bound is not None:
        info.update(_bound_info(problem, args.bound == "exact"))
    _print_info(info)
    if args.json:
        write_json(args.json, _jsonable({"format": INFO_FORMAT, **info}))
    return 0
