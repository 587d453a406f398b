"""Total-vs-max trade-off plots (the λ-sweep front of ``sine_jax.pareto``)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def _xy(points) -> tuple[np.ndarray, np.ndarray, list]:
    """``(total, max, lams)`` of Points / Results / ``(total, max)`` pairs / ``{"total", "max"}``."""
    tot, mx, lams = [], [], []
    for p in points:
        if hasattr(p, "total") and hasattr(p, "max"):
            tot.append(float(p.total))
            mx.append(float(p.max))
            lam = getattr(p, "lam", None)
            if lam is None and hasattr(p, "params"):
                lam = p.params.get("lam")
            lams.append(lam)
        elif isinstance(p, dict):
            tot.append(float(p["total"]))
            mx.append(float(p["max"]))
            lams.append(p.get("lam"))
        else:
            t, m = p
            tot.append(float(t))
            mx.append(float(m))
            lams.append(None)
    return np.asarray(tot), np.asarray(mx), lams


def plot_pareto(
    front,
    ax=None,
    reference=None,
    *,
    label: str = "ours",
    annotate: bool = True,
    title: str | None = None,
    dominated=None,
):
    """Scatter a front in the (total, max) plane, joined in order of total length.

    Args:
      front: Points of :func:`sine_jax.pareto` (``.total .max .lam``), Results, ``(total,
        max)`` pairs or dicts with those keys.
      ax: a matplotlib ``Axes`` (default: a new figure).
      reference: other points to compare with — a list like ``front`` (labelled
        "reference"), or a dict ``label -> point or list of points``, e.g. the paper's
        published ``(mean total, mean max)`` per algorithm from
        :func:`sine_jax.pareto.paper_reference`.
      label: legend label of ``front``.
      annotate: write each point's ``λ`` next to it.
      title: axes title.
      dominated: more points (same kinds as ``front``) drawn as small grey dots, e.g. the
        runs of a sweep that the front left out.
    Returns:
      the ``Axes``.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    t, m, lams = _xy(front)
    order = np.argsort(t, kind="stable")
    ax.plot(t[order], m[order], "o-", color="tab:blue", lw=1.4, ms=6, label=label, zorder=3)
    if annotate:
        for x, y, lam in zip(t, m, lams):
            if lam is not None:
                ax.annotate(
                    f"λ={float(lam):.2g}",
                    (x, y),
                    textcoords="offset points",
                    xytext=(4, 4),
                    fontsize="x-small",
                )
    if dominated is not None and len(dominated):
        dt, dm, _ = _xy(dominated)
        ax.scatter(dt, dm, s=14, color="0.6", label="dominated runs", zorder=1)
    if reference is not None:
        refs = reference if isinstance(reference, dict) else {"reference": reference}
        markers = "s^vD<>Pp*hX"
        for i, (name, pts) in enumerate(refs.items()):
            pts = (
                [pts]
                if (isinstance(pts, tuple) and len(pts) == 2 and np.isscalar(pts[0])) or hasattr(pts, "total")
                else pts
            )
            rt, rm, _ = _xy(pts)
            ax.scatter(
                rt,
                rm,
                marker=markers[i % len(markers)],
                s=45,
                label=str(name),
                zorder=2,
                edgecolors="black",
                linewidths=0.5,
            )
    ax.margins(0.1)
    ax.set_xlabel("total length Σ L_k")
    ax.set_ylabel("max length max L_k")
    ax.grid(True, alpha=0.3)
    if title is not None:
        ax.set_title(title, fontsize="medium")
    ax.legend(fontsize="small", loc="best")
    return ax
