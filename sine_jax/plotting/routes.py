"""Route maps: one colour per robot, depots as stars, an optional MST backbone underneath."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..objectives import route_lengths
from ..problem.problem import Problem, as_routes

SPHERE_METRICS = ("haversine", "geo")


def _new_ax(ax, figsize=(6, 6)):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


def route_colors(m: int) -> list:
    """``m`` distinct RGBA colours (``tab10`` up to 10, ``tab20`` up to 20, then ``hsv``)."""
    import matplotlib as mpl

    if m <= 10:
        cmap = mpl.colormaps["tab10"]
        return [cmap(k) for k in range(m)]
    if m <= 20:
        cmap = mpl.colormaps["tab20"]
        return [cmap(k) for k in range(m)]
    cmap = mpl.colormaps["hsv"]
    return [cmap(k / m) for k in range(m)]


def display_coords(problem) -> tuple[np.ndarray, float]:
    """``(n, 2)`` coordinates to draw and the axes aspect ratio.

    Planar instances use their coordinates with aspect 1. Lat/lon instances (``haversine``,
    TSPLIB ``geo``) are drawn as (longitude, latitude) in degrees — so that
    :func:`~sine_jax.plotting.plot_map_background` lines up — with longitudes unwrapped around
    their circular mean and aspect ``1 / cos(mean latitude)``.

    Raises:
      ValueError: the instance has no coordinates (explicit weights without display data).
    """
    inst = problem.instance if isinstance(problem, Problem) else problem
    if inst.coords is None:
        raise ValueError(f"problem: {inst.name} has no coordinates to plot")
    c = np.asarray(inst.coords, dtype=np.float64)
    if inst.metric not in SPHERE_METRICS:
        return c, 1.0
    if inst.metric == "geo":
        from ..problem.instance import _tsplib_geo_radians

        lat, lon = np.degrees(_tsplib_geo_radians(c[:, 0])), np.degrees(_tsplib_geo_radians(c[:, 1]))
    else:
        lat, lon = c[:, 0], c[:, 1]
    ref = np.degrees(np.angle(np.exp(1j * np.radians(lon)).mean()))
    lon = ref + (lon - ref + 180.0) % 360.0 - 180.0
    aspect = 1.0 / max(np.cos(np.radians(lat.mean())), 1e-3)
    return np.stack([lon, lat], axis=1), float(aspect)


def _fmt(problem, x: float) -> str:
    """A length for labels: kilometres for haversine (metre) instances."""
    if problem.instance.metric == "haversine":
        return f"{x / 1000:.4g} km"
    return f"{x:.4g}"


def _closed(problem: Problem, k: int, r: np.ndarray) -> np.ndarray:
    dep = problem.robot_depots
    if dep is not None:
        return np.concatenate([[dep[k]], r, [dep[k]]])
    return np.concatenate([r, r[:1]])


def _backbone_edges(problem: Problem, backbone) -> np.ndarray | None:
    if backbone is None or backbone is False:
        return None
    if backbone is True:
        from .. import priors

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
    """Draw each robot's closed route in its own colour, depots as black stars.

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
    xy, aspect = display_coords(problem)
    ax = _new_ax(ax)
    lengths = route_lengths(problem, rs)
    edges = _backbone_edges(problem, backbone)
    if edges is not None and len(edges):
        seg = np.stack([xy[edges[:, 0]], xy[edges[:, 1]]], axis=1)
        from matplotlib.collections import LineCollection

        ax.add_collection(
            LineCollection(
                seg, colors="0.55", linewidths=0.7, linestyles="--", zorder=1, label="MST backbone"
            )
        )
    cols = route_colors(problem.n_robots)
    for k, r in enumerate(rs):
        if r.size == 0:
            continue
        c = xy[_closed(problem, k, r)]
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
    if problem.robot_depots is not None:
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
    if problem.instance.metric in SPHERE_METRICS:
        ax.set_xlabel("longitude (°)")
        ax.set_ylabel("latitude (°)")
    if legend and problem.n_robots <= 20:
        ax.legend(fontsize="x-small", loc="best", framealpha=0.8)
    return ax
