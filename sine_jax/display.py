"""Where a drawing puts things: the map from an instance's coordinates to a drawing's, route
polylines along their real legs, a lat/lon box around the nodes, and one colour per robot.

Shared by the figures (:mod:`sine_jax.plotting`) and the files that draw without a figure
(:mod:`sine_jax.export`'s SVG and Leaflet maps, :mod:`sine_jax.front`'s page), so that those
need matplotlib's colours only (imported when drawn), not its figures.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .problem.instance import is_latlon, latlon_degrees, require_coords
from .problem.problem import Problem

__all__ = ["display_coords", "display_transform", "latlon_bbox", "route_colors", "route_path"]


def route_colors(m: int) -> list:
    """``m`` distinct RGBA colours (``tab10`` up to 10, ``tab20`` up to 20, then ``hsv``)."""
    import matplotlib as mpl  # deferred: matplotlib (0.15 s), off `import sine_jax.front` (the CLI)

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
    require_coords(inst, "to plot")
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
    return to_display(require_coords(inst, "to plot")), aspect


def route_path(problem: Problem, k: int, route) -> np.ndarray:
    """``(p, 2)`` polyline of robot ``k``'s route in the instance's coordinate space: every leg
    between the nodes it passes (:meth:`~sine_jax.Problem.route_nodes`: no closing leg on an
    open path) along :meth:`~sine_jax.Instance.leg_path` (a terrain leg's real path)."""
    inst = problem.instance
    nodes = problem.route_nodes(k, route)
    if inst.legs is None or nodes.size < 2:
        return require_coords(inst, "to draw routes with")[nodes]
    legs = [inst.leg_path(a, b) for a, b in zip(nodes[:-1].tolist(), nodes[1:].tolist())]
    return np.concatenate([legs[0], *(leg[1:] for leg in legs[1:])])


def latlon_bbox(problem, pad: float = 0.1) -> tuple[float, float, float, float]:
    """``(lat_min, lat_max, lon_min, lon_max)`` around a lat/lon problem's nodes, padded by
    ``pad`` × the span on each side (longitudes unwrapped as in :func:`display_coords`)."""
    inst = getattr(problem, "instance", problem)
    if not is_latlon(inst):
        raise ValueError(f"problem: {inst.name} is not a lat/lon instance (metric {inst.metric!r})")
    xy, _ = display_coords(inst)
    lo0, la0 = xy.min(0)
    lo1, la1 = xy.max(0)
    dla, dlo = max(la1 - la0, 1e-3) * pad, max(lo1 - lo0, 1e-3) * pad
    return float(max(la0 - dla, -90.0)), float(min(la1 + dla, 90.0)), float(lo0 - dlo), float(lo1 + dlo)
