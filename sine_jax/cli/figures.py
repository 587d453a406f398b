"""The commands' figures: matplotlib's Agg backend, route drawings with their map background.

matplotlib is imported inside these functions, as in :mod:`sine_jax.plotting`: it costs about
half a second of every command's start-up, and only the figure outputs need it.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from .. import plotting
from ..problem.instance import is_latlon


def use_agg() -> None:
    """Draw off-screen (matplotlib's Agg backend), unless pyplot is already in use."""
    import matplotlib  # a figure is about to be drawn (see the module docstring)

    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")


def routes_ax(problem, routes, ax=None, backbone=None, title=None):
    """:func:`sine_jax.plotting.plot_routes`, with the land/sea background for lat/lon
    instances when available."""
    if is_latlon(problem.instance):
        import matplotlib.pyplot as plt  # a figure is being drawn (see the module docstring)

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 6))
        plotting.plot_map_background(ax, plotting.latlon_bbox(problem))
    return plotting.plot_routes(problem, routes, ax=ax, backbone=backbone, title=title)


def save_routes(path: str, problem, routes, backbone: bool = False) -> None:
    """Draw ``routes`` (with the MST backbone when ``backbone``) to the image file ``path``."""
    use_agg()
    ax = routes_ax(problem, routes, backbone=True if backbone else None, title=None)
    plotting.savefig(ax, path)


def save_routes_row(path: str, problem, panels: Sequence[tuple[Any, str]]) -> None:
    """Draw several route sets side by side, ``panels`` their ``(routes, title)``, to ``path``."""
    use_agg()
    import matplotlib.pyplot as plt  # a figure is being drawn (see the module docstring)

    n = len(panels)
    _fig, axes = plt.subplots(1, n, figsize=(5 * n, 5), squeeze=False)
    for ax, (routes, title) in zip(axes[0], panels):
        routes_ax(problem, routes, ax=ax, title=title)
    plotting.savefig(axes[0, 0], path)
