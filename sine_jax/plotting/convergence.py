"""Convergence curves: best-so-far objective per iteration (optionally the iteration best)."""

from __future__ import annotations

import numpy as np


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


def plot_convergence(
    result_or_results, ax=None, *, iter_best: bool = False, logy: bool = False, title: str | None = None
):
    """Best-so-far objective ``J`` against the iteration, one line per run.

    Args:
      result_or_results: a :class:`~sine_jax.solver.Result`, a list of them, a dict
        ``label -> Result`` (or list of Results, or a history dict), or one history dict
        ``{"best": (T,), ...}``.
      ax: a matplotlib ``Axes`` (default: a new figure).
      iter_best: also draw each iteration's best ant (thin, translucent).
      logy: logarithmic y axis.
      title: axes title.
    Returns:
      the ``Axes``.
    """
    runs = _runs(result_or_results)
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 4))
    from .routes import route_colors

    cols = route_colors(max(len(runs), 1))
    for (label, h), c in zip(runs, cols):
        best = np.asarray(h["best"], dtype=np.float64)
        it = np.arange(1, best.size + 1)
        ax.plot(it, best, color=c, lw=1.6, label=label)
        if iter_best and "iter_best" in h:
            ax.plot(it, np.asarray(h["iter_best"], dtype=np.float64), color=c, lw=0.6, alpha=0.4)
    ax.set_xlabel("iteration")
    ax.set_ylabel("objective J (best so far)")
    if logy:
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    if title is not None:
        ax.set_title(title, fontsize="medium")
    if runs:
        ax.legend(fontsize="small", loc="best")
    return ax
