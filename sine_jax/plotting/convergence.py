"""Convergence curves: the run's best-so-far objective per iteration or round, across its
phases (sine+: colony, then ILS), with the phase boundaries marked."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..display import route_colors


def _runs(obj) -> list[tuple[str, dict]]:
    """Normalise the accepted inputs to ``[(label, history)]``."""
    if isinstance(obj, dict) and "best" in obj:  # a bare history dict
        return [("run", obj)]
    if isinstance(obj, dict):  # label -> Result | [Result] | history
        out = []
        for name, v in obj.items():
            items = v if isinstance(v, (list, tuple)) else [v]
            for i, r in enumerate(items):
                lab = str(name) if len(items) == 1 else f"{name} #{i}"
                out.append((lab, r if isinstance(r, dict) else r.history))
        return out
    items = obj if isinstance(obj, (list, tuple)) else [obj]
    out = []
    for r in items:
        if not hasattr(r, "history"):
            raise ValueError(
                f"results: expected a Result, a list of Results or a dict of them, got {type(r).__name__}"
            )
        out.append((f"{r.algorithm} (seed {r.seed})", r.history))
    return out


#: The x axes :func:`plot_convergence` draws against.
X_AXES = ("step", "time")


def plot_convergence(
    result_or_results,
    ax=None,
    *,
    x: str = "step",
    iter_best: bool = False,
    logy: bool = False,
    title: str | None = None,
):
    """Best-so-far objective ``J`` of each run, one line per run, over every phase of it
    (``Result.history["best"]``), with a dotted line where a phase begins and its name.

    Args:
      result_or_results: a :class:`~sine_jax.solver.Result`, a list of them, a dict
        ``label -> Result`` (or list of Results, or a history dict), or one history dict
        ``{"best": (T,), ...}`` (``"phase"`` and ``"time"`` are used where present).
      ax: a matplotlib ``Axes`` (default: a new figure).
      x: ``"step"`` (iterations and rounds, counted over the whole run) or ``"time"`` (wall
        seconds since the run started, ``history["time"]``).
      iter_best: also draw each iteration's best ant (thin, translucent; the first phase's).
      logy: logarithmic y axis.
      title: axes title.
    Returns:
      the ``Axes``.
    """
    if x not in X_AXES:
        raise ValueError(f"x: must be one of {', '.join(X_AXES)}, got {x!r}")
    runs = _runs(result_or_results)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    cols = route_colors(max(len(runs), 1))
    for (label, h), c in zip(runs, cols):
        best = np.asarray(h["best"], dtype=np.float64)
        xs = _x_values(h, best.size, x)
        ax.plot(xs, best, color=c, lw=1.6, label=label)
        if iter_best and "iter_best" in h:
            ib = np.asarray(h["iter_best"], dtype=np.float64)[: best.size]
            ax.plot(xs[: ib.size], ib, color=c, lw=0.6, alpha=0.4)
        _phase_marks(ax, h, xs, c)
    ax.set_xlabel("iteration / round" if x == "step" else "wall time (s)")
    ax.set_ylabel("objective J (best so far)")
    if logy:
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    if title is not None:
        ax.set_title(title, fontsize="medium")
    if runs:
        ax.legend(fontsize="small", loc="best")
    return ax


def _x_values(h: dict, size: int, x: str) -> np.ndarray:
    if x == "step":
        return np.arange(1, size + 1)
    if "time" not in h:
        raise ValueError("x: 'time' needs history['time'] (a run of this version of sine_jax)")
    return np.asarray(h["time"], dtype=np.float64)


def _phase_marks(ax, h: dict, xs: np.ndarray, colour) -> None:
    """A dotted line where each phase after the first begins, labelled with its name."""
    names = np.asarray(h.get("phase", []))
    if names.size != xs.size or names.size < 2:
        return
    for i in np.flatnonzero(names[1:] != names[:-1]) + 1:
        at = (xs[i - 1] + xs[i]) / 2
        ax.axvline(at, color=colour, lw=0.8, ls=":", alpha=0.7)
        ax.annotate(
            str(names[i]),
            (at, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, -3),
            textcoords="offset points",
            va="top",
            fontsize="x-small",
            color=colour,
        )
