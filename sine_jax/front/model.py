"""The trade-off front as data: :class:`FrontPoint` and :class:`Front` (host, numpy only).

A point is one solution scored in the two objectives of the trade-off, ``total = Σ_k L_k`` and
``max = max_k L_k`` (the problem's length units; route times ``L_k / v_k`` where robots have
speeds, as :func:`sine_jax.evaluate` reports them). A front keeps the points no other point
dominates, sorted by increasing total (so decreasing max).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True, eq=False)
class FrontPoint:
    """One solution on (or offered to) a front.

    Attributes:
      total, max: its ``Σ L_k`` and ``max L_k`` (re-scored on the host in float64).
      routes: ``m`` int64 target arrays (depots excluded).
      lam: the ``λ`` its search minimised ``J(λ)`` for, or ``None``.
      eps: the bound ``ε`` on every route its search kept (``max ≤ ε``, least total), or ``None``.
      seed: the seed of the run that found it.
      source: how it was found (``"lambda"``, ``"epsilon"``, ...).

    Points compare by identity.
    """

    total: float
    max: float
    routes: tuple = field(repr=False)
    lam: float | None = None
    eps: float | None = None
    seed: int = 0
    source: str = ""


def non_dominated(points: Iterable, tol: float = 1e-9) -> list:
    """The points no other point dominates in ``(total, max)``, sorted by total (then max).

    ``a`` dominates ``b`` when ``a.total <= b.total`` and ``a.max <= b.max`` with one strictly
    smaller (relative tolerance ``tol``). Of several points with equal scores the first is kept.
    Works on any objects with ``total`` and ``max`` attributes.
    """
    pts = list(points)
    order = sorted(range(len(pts)), key=lambda i: (pts[i].total, pts[i].max, i))
    out: list = []
    best_max = np.inf
    for i in order:
        p = pts[i]
        if not out or p.max < best_max - tol * max(1.0, abs(best_max)):
            out.append(p)
            best_max = p.max
    return out


@dataclass(frozen=True, eq=False)
class Front:
    """A trade-off front: non-dominated :class:`FrontPoint` s sorted by increasing total.

    Attributes:
      points: the non-dominated points (build with :meth:`from_points`, which filters).
      problem: the :class:`~sine_jax.Problem` the routes belong to, or ``None``.
      meta: how it was made (algorithm, method, time limit, runtime, runs, ...).
    """

    points: tuple
    problem: Any = field(default=None, repr=False)
    meta: dict = field(default_factory=dict)

    @classmethod
    def from_points(cls, points: Iterable, problem=None, meta: dict | None = None) -> Front:
        """The front of ``points`` (dominated points and duplicates dropped)."""
        return cls(tuple(non_dominated(points)), problem, dict(meta or {}))

    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self):
        return iter(self.points)

    def __getitem__(self, i: int) -> FrontPoint:
        return self.points[i]

    @property
    def totals(self) -> np.ndarray:
        return np.array([p.total for p in self.points], dtype=np.float64)

    @property
    def maxes(self) -> np.ndarray:
        return np.array([p.max for p in self.points], dtype=np.float64)


def as_xy(front: Front | Sequence) -> np.ndarray:
    """``(K, 2)`` float64 ``(total, max)`` of a front, points or ``(total, max)`` pairs."""
    rows = [(p.total, p.max) if hasattr(p, "total") else tuple(p) for p in front]
    return np.asarray(rows, dtype=np.float64).reshape(-1, 2)
