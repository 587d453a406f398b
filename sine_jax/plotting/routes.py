"""Route maps: one colour per robot, depots as stars, an optional MST backbone underneath."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from .. import priors
from ..display import display_coords, display_transform, route_colors, route_path
from ..objectives import route_lengths
from ..problem.instance import is_latlon, length_unit, require_coords
from ..problem.problem import Problem, as_routes

__all__ = ["display_coords", "display_transform", "plot_routes", "route_colors", "route_path"]


def _new_ax(ax, figsize=(6, 6)):
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def _fmt(problem, x: float) -> str:
    """A length for labels, in :func:`~sine_jax.problem.instance.length_unit` (km for metres)."""
    unit, div = length_unit(problem.instance)
    return f"{x / div:.4g} km" if unit == "km" else f"{x:.4g}"


def _backbone_edges(problem: Problem, backbone) -> np.ndarray | None:
    if backbone is None or backbone is False:
        return None
    if backbone is True:
        backbone = priors.mst(problem)
    edges = getattr(backbone, "edges", backbone)
    e = np.asarray(edges, dtype=np.int64)
    if e.ndim != 2 or e.shape[1] != 2:
        raise ValueError(f"backbone: expected (E, 2) edges or a SpanningTree, got shape {e.shape}")
    return e


def plot_routes(
    problem: Problem,
    routes: Sequence,
    ax=None,
    backbone=None,
    title: str | None = None,
    *,
    legend: bool = True,
    s: float = 10.0,
    lw: float = 1.4,
):
    """Draw each robot's route in its own colour, depots as black stars: every leg between the
    nodes it passes (:meth:`~sine_jax.Problem.route_nodes`), along its real path where the
    instance has one (:meth:`~sine_jax.Instance.leg_path`, a terrain's shortest paths).

    Args:
      problem: the :class:`~sine_jax.Problem` the routes solve.
      routes: ``m`` target arrays (depots excluded), e.g. ``Result.routes``.
      ax: a matplotlib ``Axes`` (default: a new 6×6 in figure).
      backbone: ``None``; ``True`` to overlay the problem's MST (``priors.mst``); a
        ``SpanningTree`` or an ``(E, 2)`` edge array to overlay those edges (grey, dashed).
      title: axes title (default: instance, team size, total and max length).
      legend: show a legend with each robot's length.
      s, lw: marker size and route line width.
    Returns:
      the ``Axes``.
    """
    rs = as_routes(routes)
    if len(rs) != problem.n_robots:
        raise ValueError(f"routes: expected {problem.n_robots} routes, got {len(rs)}")
    to_display, aspect = display_transform(problem)
    xy = to_display(require_coords(problem.instance, "to plot"))
    ax = _new_ax(ax)
    lengths = route_lengths(problem, rs)
    _draw_backbone(ax, xy, _backbone_edges(problem, backbone))
    cols = route_colors(problem.n_robots)
    for k, r in enumerate(rs):
        if r.size == 0:
            continue
        c = to_display(route_path(problem, k, r))
        ax.plot(
            c[:, 0],
            c[:, 1],
            "-",
            color=cols[k],
            lw=lw,
            zorder=2,
            label=f"robot {k}: {_fmt(problem, lengths[k])} ({r.size})",
        )
        ax.scatter(xy[r, 0], xy[r, 1], s=s, color=cols[k], zorder=3)
    _draw_depots(ax, problem, xy, s)
    _finish(ax, problem, aspect, lengths, title, legend)
    return ax


def _draw_backbone(ax, xy: np.ndarray, edges: np.ndarray | None) -> None:
    """The backbone's edges between display positions ``xy``: grey, dashed, under the routes."""
    if edges is None or not len(edges):
        return
    seg = list(np.stack([xy[edges[:, 0]], xy[edges[:, 1]]], axis=1))  # (E,) segments of 2 points
    ax.add_collection(
        LineCollection(seg, colors="0.55", linewidths=0.7, linestyles="--", zorder=1, label="MST backbone")
    )


def _draw_depots(ax, problem: Problem, xy: np.ndarray, s: float) -> None:
    """The problem's depots as black stars over the routes."""
    if problem.robot_depots is None:
        return
    d = xy[np.unique(problem.robot_depots)]
    ax.scatter(
        d[:, 0],
        d[:, 1],
        marker="*",
        s=16 * s,
        color="black",
        edgecolors="white",
        linewidths=0.5,
        zorder=4,
        label="depot",
    )


def _finish(
    ax, problem: Problem, aspect: float, lengths: np.ndarray, title: str | None, legend: bool
) -> None:
    """Aspect, limits, title (default: instance, team size, total and max length), the lat/lon
    axis labels and the legend (up to 20 robots)."""
    # Fixed limits (e.g. set by plot_map_background) keep the data box; otherwise fit the data.
    fixed = not (ax.get_autoscalex_on() and ax.get_autoscaley_on())
    ax.set_aspect(aspect, adjustable="box" if fixed else "datalim")
    ax.autoscale_view()
    if title is None:
        title = (
            f"{problem.instance.name}: {problem.n_robots} robots, total {_fmt(problem, lengths.sum())}, "
            f"max {_fmt(problem, lengths.max())}"
        )
    ax.set_title(title, fontsize="medium")
    if is_latlon(problem.instance):
        ax.set_xlabel("longitude (°)")
        ax.set_ylabel("latitude (°)")
    if legend and problem.n_robots <= 20:
        ax.legend(fontsize="x-small", loc="best", framealpha=0.8)
