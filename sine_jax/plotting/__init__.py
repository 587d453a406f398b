"""Figures: routes, partitions, convergence, Pareto fronts, a land/sea map background.

Every function draws on an optional matplotlib ``ax`` (a new figure when ``None``) and returns
the ``Axes``; nothing calls ``plt.show()``, so the module works under the ``Agg`` backend.
"""

from pathlib import Path

import matplotlib.pyplot as plt

from ..display import latlon_bbox
from .convergence import plot_convergence
from .geo import land_mask, plot_map_background
from .pareto import plot_pareto
from .partition import plot_partition
from .routes import display_coords, display_transform, plot_routes, route_colors, route_path

__all__ = [
    "display_coords",
    "display_transform",
    "land_mask",
    "latlon_bbox",
    "plot_convergence",
    "plot_map_background",
    "plot_pareto",
    "plot_partition",
    "plot_routes",
    "route_colors",
    "route_path",
    "savefig",
]


def savefig(ax, path, dpi: int = 110) -> None:
    """Save the figure holding ``ax`` to ``path`` (parent folders created) and close it."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig = ax.figure
    fig.savefig(p, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
