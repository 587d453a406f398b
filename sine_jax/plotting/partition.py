"""Plot a partition of the targets."""

from __future__ import annotations

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np

from ..priors._geometry import planar_coords


def plot_partition(problem, labels, ax=None, *, tours=None, title: str | None = None, s: float = 12.0):
    """Scatter the targets coloured by subset, depots as black stars.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      labels: ``(n,)`` labels from :func:`~sine_jax.priors.partition` (``-1`` on depots).
      ax: a matplotlib ``Axes`` (default: a new figure).
      tours: optional list of node-id cycles drawn as closed lines.
      title: axes title (default: instance name and team size).
      s: marker size.
    Returns:
      the ``Axes``.
    """
    xy = planar_coords(problem.instance)
    if xy is None:
        raise ValueError(f"problem: {problem.instance.name} has no coordinates to plot")
    lab = np.asarray(labels, dtype=np.int64)
    if lab.shape != (problem.n,):
        raise ValueError(f"labels: expected shape ({problem.n},), got {lab.shape}")
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    cmap = mpl.colormaps["tab10" if problem.n_robots <= 10 else "tab20"]
    for k in range(problem.n_robots):
        pts = xy[lab == k]
        ax.scatter(pts[:, 0], pts[:, 1], s=s, color=cmap(k % cmap.N), label=f"robot {k} ({len(pts)})")
    if tours is not None:
        for k, t in enumerate(tours):
            c = xy[np.r_[np.asarray(t), np.asarray(t)[:1]]]
            ax.plot(c[:, 0], c[:, 1], lw=0.8, color=cmap(k % cmap.N))
    if problem.robot_depots is not None:
        d = xy[np.unique(problem.robot_depots)]
        ax.scatter(d[:, 0], d[:, 1], marker="*", s=12 * s, color="black", label="depot", zorder=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title if title is not None else f"{problem.instance.name}: {problem.n_robots} robots")
    ax.legend(fontsize="small", loc="best")
    return ax
