"""The total-vs-max trade-off: a λ-sweep in one batched call, filtered to non-dominated points.

Minimising ``J(λ) = λ·Σ L_k + (1−λ)·max L_k`` for several ``λ`` traces (part of) the Pareto
front of the two objectives (paper §3.1). :func:`pareto` runs the whole sweep — every ``λ`` and
seed — as one ``vmap``-ed :func:`~sine_jax.solver.solve_batch` call and keeps the points no other
point dominates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .front.model import non_dominated
from .objectives import check_lam_mu
from .solver import solve_batch


@dataclass(frozen=True, eq=False)
class Point:
    """One solution on the front.

    Attributes:
      lam: the ``λ`` it was optimised for.
      total, max: its ``Σ L_k`` and ``max L_k``.
      routes: ``m`` target arrays (depots excluded).
      seed: the run's seed.
      objective: ``J`` under its own ``λ`` (and the run's ``μ``).
      result: the full :class:`~sine_jax.solver.Result` (history, runtime ...).

    Points compare by identity (``p in front`` asks whether that run made the front).
    """

    lam: float
    total: float
    max: float
    routes: list
    seed: int
    objective: float = float("nan")
    partition: str | None = None
    result: Any = field(default=None, repr=False, compare=False)


def _check_lams(lams) -> list[float]:
    try:
        vals = [float(v) for v in lams]
    except (TypeError, ValueError):
        raise ValueError(f"lams: expected a sequence of numbers in [0, 1], got {lams!r}") from None
    if not vals:
        raise ValueError("lams: need at least one λ value")
    check_lam_mu(np.asarray(vals), 0.0)
    return vals


def _nearest(vals: list[float], v) -> float:
    """The requested λ a run's (float32-stored) λ came from."""
    return min(vals, key=lambda x: abs(x - float(v)))


def pareto(
    problem,
    algorithm: str = "sine+",
    lams: Sequence[float] = (0.0, 0.25, 0.5, 0.75, 1.0),
    seed: int = 0,
    seeds: Sequence[int] | None = None,
    all_points: bool = False,
    partition: Any = None,
    **kw: Any,
) -> list[Point]:
    """Sweep ``λ`` (× seeds) in one batched run and return the non-dominated (total, max) points.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      algorithm: a name in :data:`sine_jax.ALGORITHMS`.
      lams: the ``λ`` values, each in ``[0, 1]``.
      seed: the seed when ``seeds`` is not given.
      seeds: several seeds: every (seed, λ) pair is a run; all runs compete for the front.
      all_points: return every run's point (sorted by total), not only the non-dominated ones.
      partition: a partition method, a label array, or a list of methods (``["angle",
        "kmeans", "mst"]``): each method is one more batched run, and all compete. With one
        fixed partition the robots' target sets do not change with ``λ``, so the front tends
        to collapse to a few points; sweeping partitions widens it.
      **kw: passed to :func:`~sine_jax.solver.solve_batch` (``n_ants``, ``n_iters``,
        ``time_limit``, ``partition``, ``progress``, any Params field such as ``mu``).
    Returns:
      the front as :class:`Point` s sorted by increasing total (so decreasing max).
    """
    lam_vals = _check_lams(lams)
    seed_list = [seed] if seeds is None else list(seeds)
    parts = partition if isinstance(partition, (list, tuple)) else [partition]
    if not parts:
        raise ValueError("partition: need at least one partition method")
    runs = []
    for part in parts:
        name = part if isinstance(part, str) else ("default" if part is None else "labels")
        runs += [
            (name, r)
            for r in solve_batch(problem, algorithm, seeds=seed_list, lams=lam_vals, partition=part, **kw)
        ]
    pts = [
        Point(
            lam=_nearest(lam_vals, r.params.get("lam", np.nan)),
            total=float(r.total),
            max=float(r.max),
            routes=r.routes,
            seed=int(r.seed),
            objective=float(r.objective),
            partition=name,
            result=r,
        )
        for name, r in runs
    ]
    if all_points:
        return sorted(pts, key=lambda p: (p.total, p.max))
    return non_dominated(pts)
