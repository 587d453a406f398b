"""A land/sea background for lat/lon scenarios (the paper's Antarctica field test).

Uses the optional ``global-land-mask`` package (``pip install 'sine_jax[geo]'``); without it
:func:`plot_map_background` leaves the axes as they are and warns once.
"""

from __future__ import annotations

import warnings

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

_warned = False


def land_mask(latlon_bbox, resolution: int = 300) -> np.ndarray | None:
    """``(resolution, resolution)`` bool grid, ``True`` on land (row 0 = southern edge), or
    ``None`` when ``global-land-mask`` is not installed."""
    try:  # optional (the geo extra): without it, no mask
        from global_land_mask import globe
    except ImportError:
        return None
    la0, la1, lo0, lo1 = _check_bbox(latlon_bbox)
    lat = np.linspace(la0, la1, resolution)
    lon = np.linspace(lo0, lo1, resolution)
    lon = (lon + 180.0) % 360.0 - 180.0  # unwrapped longitudes back into [-180, 180)
    LON, LAT = np.meshgrid(lon, lat)
    return np.asarray(globe.is_land(LAT, LON), dtype=bool)


def _check_bbox(b) -> tuple[float, float, float, float]:
    try:
        la0, la1, lo0, lo1 = (float(v) for v in b)
    except (TypeError, ValueError):
        raise ValueError(f"latlon_bbox: expected (lat_min, lat_max, lon_min, lon_max), got {b!r}") from None
    if not (-90 <= la0 < la1 <= 90) or not lo0 < lo1 or not np.all(np.isfinite([lo0, lo1])):
        raise ValueError(f"latlon_bbox: need -90 <= lat_min < lat_max <= 90 and lon_min < lon_max, got {b!r}")
    return la0, la1, lo0, lo1


def plot_map_background(ax, latlon_bbox, *, resolution: int = 300, land="#d9cfb8", sea="#bcd7ea"):
    """Draw land and sea inside ``latlon_bbox`` as an image under everything else.

    The image lies in (longitude, latitude) degrees, the frame :func:`plot_routes` uses for
    lat/lon instances, so call this on the same ``ax`` before or after drawing routes.

    Args:
      ax: a matplotlib ``Axes`` (``None``: a new figure).
      latlon_bbox: ``(lat_min, lat_max, lon_min, lon_max)``, e.g. :func:`latlon_bbox`.
      resolution: grid cells per side.
      land, sea: colours.
    Returns:
      the ``Axes`` (unchanged, with a warning, when ``global-land-mask`` is missing).
    """
    global _warned
    la0, la1, lo0, lo1 = _check_bbox(latlon_bbox)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    mask = land_mask((la0, la1, lo0, lo1), resolution)
    if mask is None:
        if not _warned:
            warnings.warn(
                "plot_map_background: global-land-mask is not installed "
                "(pip install 'sine_jax[geo]'); no background drawn",
                stacklevel=2,
            )
            _warned = True
        return ax
    ax.imshow(
        mask.astype(float),
        extent=(lo0, lo1, la0, la1),
        origin="lower",
        cmap=ListedColormap([sea, land]),
        vmin=0,
        vmax=1,
        interpolation="nearest",
        aspect="auto",
        zorder=0,
    )
    ax.set_xlim(lo0, lo1)
    ax.set_ylim(la0, la1)
    return ax
