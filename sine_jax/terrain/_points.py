"""The points of :meth:`sine_jax.Terrain.instance`: their checks, and how error messages name
them (index, label, position; a long list shortened to "and k more")."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Points an error message names before "and k more".
_SHOW = 8


def _check_snap(snap) -> int:
    if isinstance(snap, (bool, np.bool_)) or not isinstance(snap, (int, np.integer)) or snap < 0:
        raise ValueError(f"snap: expected a whole number of cells >= 0, got {snap!r}")
    return int(snap)


def _check_points(points) -> np.ndarray:
    """``points`` as a finite ``(n, 2)`` float64 array, ``n ≥ 1``.

    Raises:
      ValueError: another shape, or a non-finite coordinate (naming the point).
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
        raise ValueError(f"points: expected an (n, 2) array with n >= 1, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = int(np.argwhere(~np.isfinite(p))[0, 0])
        raise ValueError(f"points: point {bad} has a non-finite coordinate {p[bad].tolist()}")
    return p


def _check_labels(labels: Sequence | None, n: int) -> list[str] | None:
    """``labels`` as ``n`` strings, or ``None``.

    Raises:
      ValueError: not ``n`` of them.
    """
    if labels is None:
        return None
    out = [str(v) for v in labels]
    if len(out) != n:
        raise ValueError(f"labels: {len(out)} labels for {n} points")
    return out


@dataclass(frozen=True)
class _PointNames:
    """How error messages name points: index, label, position."""

    p: np.ndarray
    labels: list[str] | None

    def who(self, i: int) -> str:
        """``point i`` and its label."""
        return f"point {i}" + (f" ({self.labels[i]!r})" if self.labels is not None else "")

    def where(self, i: int) -> str:
        """:meth:`who` and the point's position."""
        return f"{self.who(i)} at {self.p[i].tolist()}"


def _lies(idx) -> str:
    return "lies" if len(idx) == 1 else "lie"


def _listing(idx, name) -> str:
    """``point 3 (…)`` / ``points 3 (…), 7 (…) and 2 more``: ``name(i)`` starts with "point "."""
    idx = [int(i) for i in idx]
    shown = [name(i) for i in idx[:_SHOW]]
    if len(idx) == 1:
        return shown[0]
    more = f" and {len(idx) - _SHOW} more" if len(idx) > _SHOW else ""
    return "points " + ", ".join(x.removeprefix("point ") for x in shown) + more
