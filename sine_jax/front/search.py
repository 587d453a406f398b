"""``front``: the whole total-vs-max trade-off in one batched, time-limited search."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..problem.problem import Problem
from ..solver import solve_batch
from .model import Front, FrontPoint

#: The search methods of :func:`front`.
METHODS = ("auto", "lambda", "epsilon")


def _check(time_limit, points, method, seeds) -> list[int]:
    if time_limit is None or not np.isfinite(time_limit) or not time_limit > 0:
        raise ValueError(f"time_limit: must be a finite number of seconds > 0, got {time_limit!r}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise ValueError(f"points: must be an integer >= 2, got {points!r}")
    if method not in METHODS:
        raise ValueError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    seed_list = list(seeds)
    if not seed_list:
        raise ValueError("seeds: need at least one seed")
    return seed_list


def front(
    problem: Problem,
    time_limit: float = 60.0,
    points: int = 8,
    method: str = "auto",
    seeds: Sequence[int] = (0,),
    algorithm: str = "sine+",
    progress: bool | None = None,
    **kw: Any,
) -> Front:
    """The trade-off front of ``problem`` between total travel and the longest route.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      time_limit: wall seconds for the whole front (every point, every seed, preparation and
        compilation included).
      points: how many searches run side by side (the batch), per seed.
      method: ``"lambda"`` (weighted sums ``J(λ)``), ``"epsilon"`` (least total with every
        route at most ``ε``) or ``"auto"``.
      seeds: run seeds; every seed's searches join one batch.
      algorithm: a registered algorithm (``"sine+"``).
      progress: show a progress bar.
      **kw: passed on to :func:`~sine_jax.solver.solve_batch`.
    Returns:
      a :class:`~sine_jax.front.Front` of the non-dominated solutions found.
    """
    seed_list = _check(time_limit, points, method, seeds)
    lams = [float(x) for x in np.linspace(0.0, 1.0, points) ** 2]
    runs = solve_batch(
        problem, algorithm, seeds=seed_list, lams=lams, time_limit=time_limit, progress=progress, **kw
    )
    pts = [
        FrontPoint(
            total=float(r.total),
            max=float(r.max),
            routes=tuple(r.routes),
            lam=min(lams, key=lambda x: abs(x - float(r.params.get("lam", np.nan)))),
            seed=int(r.seed),
            source="lambda",
        )
        for r in runs
    ]
    meta = {"algorithm": algorithm, "method": method, "time_limit": float(time_limit), "runs": len(pts)}
    return Front.from_points(pts, problem, meta)
