"""The trade-off front as data: :class:`FrontPoint` and :class:`Front` (host, numpy only).

A point is one solution scored in the two objectives of the trade-off, ``total = Σ_k L_k`` and
``max = max_k L_k`` (the problem's length units; route times ``L_k / v_k`` where robots have
speeds, as :func:`sine_jax.evaluate` reports them). A front keeps the points no other point
dominates, sorted by increasing total (so decreasing max).

Quality indicators, both objectives minimised: :func:`hypervolume` (the area a front dominates
below a reference point, :func:`reference_point`) and Zitzler's binary ε-indicators
:func:`epsilon_additive` and :func:`epsilon_multiplicative`. A front is saved as
``sine_jax.front/2`` JSON (:meth:`Front.to_json`, :func:`read_front_json`, which also reads the
older ``sine_jax.front/1`` files of ``sine-jax pareto``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..solution_io import (
    FRONT2_FORMAT,
    FRONT_FORMAT,
    atomic_write_text,
    front2_dict,
    front_point,
    read_json,
)
from .html import display_unit, point_label, write_front_html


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

    # ------------------------------------------------------------------ indicators
    def hypervolume(self, ref: Sequence[float]) -> float:
        """:func:`hypervolume` of this front below ``ref = (total_ref, max_ref)``."""
        return hypervolume(self, ref)

    def epsilon_additive(self, other: Front | Sequence) -> float:
        """:func:`epsilon_additive` ``I_ε+(self, other)``."""
        return epsilon_additive(self, other)

    def epsilon_multiplicative(self, other: Front | Sequence) -> float:
        """:func:`epsilon_multiplicative` ``I_ε×(self, other)``."""
        return epsilon_multiplicative(self, other)

    # ------------------------------------------------------------------ files
    def to_dict(self, problem: Any = None) -> dict:
        """The ``sine_jax.front/2`` record of this front (:func:`~sine_jax.solution_io.front2_dict`):
        the problem's fields, :attr:`meta` and every point's total, max, lam, eps, seed, source
        and routes. ``problem`` defaults to :attr:`problem`; the routes are validated against it.

        Raises:
          ValueError: no problem, or a point's routes do not solve it.
        """
        prob = self.problem if problem is None else problem
        if prob is None:
            raise ValueError("problem: the front has no problem; pass problem= (the file records it)")
        return front2_dict(prob, [_point_fields(p) for p in self.points], self.meta)

    def to_json(self, path: str | os.PathLike, problem: Any = None) -> Path:
        """Write :meth:`to_dict` as JSON to ``path`` atomically (parent folders are created).

        Returns:
          the path written.
        """
        text = json.dumps(self.to_dict(problem), indent=1, allow_nan=False) + "\n"
        return atomic_write_text(path, text)

    @classmethod
    def read_json(cls, path: str | os.PathLike, problem: Any = None) -> Front:
        """:func:`read_front_json`."""
        return read_front_json(path, problem)

    def write_html(
        self, path: str | os.PathLike, problem: Any = None, title: str | None = None, **kw
    ) -> Path:
        """:func:`sine_jax.front.html.write_front_html`: the front explorer page."""
        return write_front_html(path, self, problem, title, **kw)

    def plot(
        self, ax=None, *, label: str = "front", title: str | None = None, annotate: bool = True, color=None
    ):
        """Draw the front in the (total, max) plane (:func:`sine_jax.plotting.plot_pareto`).

        Lengths are shown in the problem's display unit (km for lat/lon instances) when the
        front has a problem, else as they are.

        Args:
          ax: a matplotlib ``Axes`` (default: a new figure).
          label: legend label.
          title: axes title.
          annotate: write each point's ``λ`` (or ``ε``, in the display unit) next to it.
          color: the front's colour (default ``plot_pareto``'s), e.g. to tell fronts apart.
        Returns:
          the ``Axes``.
        """
        from ..plotting.pareto import plot_pareto  # deferred: pyplot (0.6 s), off `import sine_jax.front`

        unit, scale = display_unit(self.problem)
        xy = [(p.total / scale, p.max / scale) for p in self.points]
        ax = plot_pareto(xy, ax=ax, label=label, annotate=False, title=title)
        if color is not None:
            ax.lines[-1].set_color(color)
        if annotate:
            for (x, y), p in zip(xy, self.points):
                text = point_label(p, scale)
                if text:
                    ax.annotate(text, (x, y), textcoords="offset points", xytext=(4, 4), fontsize="x-small")
        if unit:
            ax.set_xlabel(f"total length Σ L_k ({unit})")
            ax.set_ylabel(f"max length max L_k ({unit})")
        return ax


def as_xy(front: Front | Sequence) -> np.ndarray:
    """``(K, 2)`` float64 ``(total, max)`` of a front, points or ``(total, max)`` pairs.

    Raises:
      ValueError: an item that is neither a point nor a pair.
    """
    rows = [(p.total, p.max) if hasattr(p, "total") else tuple(p) for p in front]
    xy = np.asarray(rows, dtype=np.float64)
    if xy.size == 0:
        return xy.reshape(0, 2)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"points: expected (total, max) pairs or points, got an array of shape {xy.shape}")
    return xy


# ----------------------------------------------------------------------------- indicators
def _objectives(points: Any, what: str, positive: bool = False, empty: bool = False) -> np.ndarray:
    """:func:`as_xy` of ``points``, checked finite (and ``> 0`` when ``positive``) and, unless
    ``empty``, non-empty."""
    try:
        xy = as_xy(points)
    except TypeError:
        raise ValueError(f"{what}: expected a Front, points or (total, max) pairs, got {points!r}") from None
    except ValueError as e:  # as_xy names the field "points"
        raise ValueError(f"{what}: {str(e).removeprefix('points: ')}") from None
    if not len(xy) and not empty:
        raise ValueError(f"{what}: need at least one point")
    bad = ~np.isfinite(xy).all(axis=1) | (positive & ~(xy > 0).all(axis=1))
    if bad.any():
        need = "finite and > 0 (the multiplicative ε divides by them)" if positive else "finite"
        raise ValueError(f"{what}: every total and max must be {need}, got {tuple(xy[bad][0].tolist())}")
    return xy


def _reference(ref: Any) -> tuple[float, float]:
    """``ref`` as two finite floats ``(total_ref, max_ref)``."""
    try:
        t, m = (float(v) for v in ref)
    except (TypeError, ValueError):
        raise ValueError(f"ref: expected (total_ref, max_ref), got {ref!r}") from None
    if not (math.isfinite(t) and math.isfinite(m)):
        raise ValueError(f"ref: expected two finite numbers, got {ref!r}")
    return t, m


def hypervolume(points: Front | Sequence, ref: Sequence[float]) -> float:
    """The area of the (total, max) plane that ``points`` dominate, bounded by ``ref``.

    Both objectives are minimised: the region is the union of the boxes ``[t, t_ref] × [m,
    m_ref]`` over the points ``(t, m)``; points not strictly below ``ref`` in both objectives
    add nothing. Exact: one sweep in order of total, ``O(K log K)``.

    Args:
      points: a :class:`Front`, points with ``total`` / ``max`` or ``(total, max)`` pairs (may
        be empty; dominated points are allowed and change nothing).
      ref: ``(total_ref, max_ref)``, e.g. :func:`reference_point` of the fronts compared.
    Returns:
      the area, in (length unit)² — the problem's own units, as the points'.
    Raises:
      ValueError: ``ref`` is not two finite numbers, or a point is not finite.
    """
    rt, rm = _reference(ref)
    xy = _objectives(points, "points", empty=True)
    xy = xy[(xy[:, 0] < rt) & (xy[:, 1] < rm)]
    area, ceiling = 0.0, rm
    for t, m in xy[np.lexsort((xy[:, 1], xy[:, 0]))]:
        if m < ceiling:  # a strip from t to the reference, between this max and the lowest so far
            area += (rt - t) * (ceiling - m)
            ceiling = m
    return float(area)


def reference_point(*fronts: Front | Sequence, factor: float = 1.1) -> tuple[float, float]:
    """``factor`` × the worst total and the worst max over all the fronts' points: a shared
    hypervolume reference for comparing fronts, in their length units (lengths are ``>= 0``, so
    with ``factor > 1`` even the extreme points add area).

    Raises:
      ValueError: no points at all, a point that is not finite, or ``factor`` not finite ``>= 1``.
    """
    f = float(factor) if isinstance(factor, (int, float, np.integer, np.floating)) else math.nan
    if isinstance(factor, bool) or not 1.0 <= f < math.inf:
        raise ValueError(f"factor: expected a finite number >= 1, got {factor!r}")
    parts = [_objectives(x, f"fronts[{i}]", empty=True) for i, x in enumerate(fronts)]
    xy = _objectives(np.concatenate(parts) if parts else [], "fronts")
    worst = xy.max(axis=0)
    return float(f * worst[0]), float(f * worst[1])


def epsilon_additive(a: Front | Sequence, b: Front | Sequence) -> float:
    """Zitzler's additive ε-indicator ``I_ε+(A, B)``: the least ``ε`` such that every point
    ``q`` of ``b`` is weakly dominated by some point ``p`` of ``a`` moved by ``−ε``
    (``p_i − ε <= q_i`` in both objectives).

    ``I_ε+(A, B) = max_q min_p max_i (p_i − q_i)``, in the points' length units. It is ``<= 0``
    exactly when ``a`` weakly dominates every point of ``b``; ``I_ε+(A, A) = 0``.

    Raises:
      ValueError: an empty set, or a point that is not finite.
    """
    pa, pb = _objectives(a, "a"), _objectives(b, "b")
    gap = (pa[:, None, :] - pb[None, :, :]).max(axis=-1)  # (|A|, |B|): how far p is from covering q
    return float(gap.min(axis=0).max())


def epsilon_multiplicative(a: Front | Sequence, b: Front | Sequence) -> float:
    """Zitzler's multiplicative ε-indicator ``I_ε×(A, B)``: the least factor ``ε`` such that
    every point ``q`` of ``b`` is covered by some point ``p`` of ``a`` with ``p_i <= ε·q_i`` in
    both objectives.

    ``I_ε×(A, B) = max_q min_p max_i p_i / q_i`` (no unit). It is ``<= 1`` exactly when ``a``
    weakly dominates every point of ``b``; ``I_ε×(A, A) = 1``.

    Raises:
      ValueError: an empty set, or a total or max that is not finite and ``> 0``.
    """
    pa, pb = _objectives(a, "a", positive=True), _objectives(b, "b", positive=True)
    ratio = (pa[:, None, :] / pb[None, :, :]).max(axis=-1)
    return float(ratio.min(axis=0).max())


# ----------------------------------------------------------------------------- JSON
_SCALARS = (type(None), bool, int, float, str, np.integer, np.floating, np.bool_)


def _point_fields(p: Any) -> dict:
    """A point's :class:`FrontPoint` fields for the file: the routes and every field whose value
    is a JSON scalar (a field holding an object, such as a run's result, stays out)."""
    out = {f.name: getattr(p, f.name, f.default) for f in dataclasses.fields(FrontPoint)}
    return {k: v for k, v in out.items() if k == "routes" or isinstance(v, _SCALARS)}


def _point(rec: dict) -> FrontPoint:
    """A :class:`FrontPoint` of a checked point record (keys that are not fields are ignored)."""
    names = {f.name for f in dataclasses.fields(FrontPoint)}
    kw = {k: v for k, v in rec.items() if k in names}
    kw["routes"] = tuple(rec["routes"])
    return FrontPoint(**kw)


def read_front_json(path: str | os.PathLike, problem: Any = None) -> Front:
    """Read a front file: ``sine_jax.front/2`` (:meth:`Front.to_json`, ``sine-jax front
    --json``) or the older ``sine_jax.front/1`` (``sine-jax pareto --json``: its non-dominated
    ``front`` points, read as ``source="lambda"``, the algorithm in ``meta``).

    Args:
      path: the JSON file.
      problem: when given, the recorded instance, team, depots and bounds must match it
        (:func:`~sine_jax.solution_io.check_problem`), every route set is validated against
        it, and each point's total and max must match its routes' re-scoring.
    Returns:
      the :class:`Front` (its ``problem`` is ``problem``).
    Raises:
      ValueError: not a front file, or a field that is wrong, naming the file and the field.
    """
    rec = read_json(path, problem)
    fmt = rec["format"]
    if fmt == FRONT2_FORMAT:
        return Front.from_points([_point(pt) for pt in rec["points"]], problem, rec.get("meta", {}))
    if fmt != FRONT_FORMAT:
        raise ValueError(f"{path}: format: expected {FRONT2_FORMAT!r} or {FRONT_FORMAT!r}, got {fmt!r}")
    pts = []
    for i, pt in enumerate(rec["front"]):
        old = {k: pt.get(k) for k in ("total", "max", "lam", "seed", "routes")}
        pts.append(_point({**front_point(old, f"{path}: front[{i}]", problem), "source": "lambda"}))
    meta = {"algorithm": rec.get("algorithm"), "method": "lambda", "runs": len(rec["runs"]), "format": fmt}
    return Front.from_points(pts, problem, meta)
