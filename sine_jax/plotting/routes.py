"""Route maps: one colour per robot, depots as stars, an optional MST backbone underneath."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..objectives import route_lengths
from ..problem.instance import is_latlon, latlon_degrees, length_unit
from ..problem.problem import Problem, as_routes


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


def display_transform(problem) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """``(to_display, aspect)``: the map from positions in the instance's coordinate space
    (its nodes, its legs' paths) to the drawing's, and the axes aspect ratio.

    Planar instances are drawn as they are with aspect 1. Lat/lon instances
    (:func:`~sine_jax.problem.instance.is_latlon`: ``haversine``, TSPLIB ``geo``, a lat/lon
    terrain) are drawn as (longitude, latitude) in degrees — so that
    :func:`~sine_jax.plotting.plot_map_background` lines up — with longitudes unwrapped around
    the nodes' circular mean and aspect ``1 / cos(mean latitude)``.

    Raises:
      ValueError: the instance has no coordinates (explicit weights without display data).
    """
    inst = problem.instance if isinstance(problem, Problem) else problem
    if inst.coords is None:
        raise ValueError(f"problem: {inst.name} has no coordinates to plot")
    if not is_latlon(inst):
        return (lambda p: np.asarray(p, dtype=np.float64)), 1.0
    ll = latlon_degrees(inst)
    ref = float(np.degrees(np.angle(np.exp(1j * np.radians(ll[:, 1])).mean())))
    aspect = 1.0 / max(np.cos(np.radians(ll[:, 0].mean())), 1e-3)

    def to_display(points: np.ndarray) -> np.ndarray:
        lat, lon = latlon_degrees(inst, points).T
        return np.stack([ref + (lon - ref + 180.0) % 360.0 - 180.0, lat], axis=-1)

    return to_display, float(aspect)


def display_coords(problem) -> tuple[np.ndarray, float]:
    """``(n, 2)`` node coordinates to draw and the axes aspect ratio (:func:`display_transform`)."""
    inst = problem.instance if isinstance(problem, Problem) else problem
    to_display, aspect = display_transform(inst)
    return to_display(inst.coords), aspect


def route_path(problem: Problem, k: int, route) -> np.ndarray:
    """``(p, 2)`` polyline of robot ``k``'s route in the instance's coordinate space: every leg
    between the nodes it passes (:meth:`~sine_jax.Problem.route_nodes`: no closing leg on an
    open path) along :meth:`~sine_jax.Instance.leg_path` (a terrain leg's real path)."""
    inst = problem.instance
    nodes = problem.route_nodes(k, route)
    if inst.legs is None or nodes.size < 2:
        return inst.coords[nodes]
    legs = [inst.leg_path(a, b) for a, b in zip(nodes[:-1].tolist(), nodes[1:].tolist())]
    return np.concatenate([legs[0], *(leg[1:] for leg in legs[1:])])


def _fmt(problem, x: float) -> str:
    """A length for labels, in :func:`~sine_jax.problem.instance.length_unit` (km for metres)."""
    unit, div = length_unit(problem.instance)
    return f"{x / div:.4g} km" if unit == "km" else f"{x:.4g}"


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
    xy = to_display(problem.instance.coords)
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
    if is_latlon(problem.instance):
        ax.set_xlabel("longitude (°)")
        ax.set_ylabel("latitude (°)")
    if legend and problem.n_robots <= 20:
        ax.legend(fontsize="x-small", loc="best", framealpha=0.8)
    return ax
