"""Optional packages: whether one can be imported, and the one message that says what needs it.

The writers and terrains that need an optional package import it where they use it; a command
that will use them asks :func:`require` first, before any work (``sine-jax solve … --html``
on a lat/lon problem without folium fails at once, not after the solve). Standard library
only, and :func:`available` imports nothing.
"""

from __future__ import annotations

import importlib.util
import sys

#: Optional package → what needs it, and how to install it.
OPTIONAL = {
    "folium": "write_html: lat/lon maps need folium: pip install 'sine_jax[geo]'",
    "global_land_mask": "Terrain.land / Terrain.sea need global-land-mask: pip install 'sine_jax[geo]'",
    "rasterio": "Terrain.from_geotiff needs rasterio: pip install 'sine_jax[geotiff]'",
}


def available(module: str) -> bool:
    """Whether ``module`` can be imported (found on the path, or imported already; a module
    blocked with ``sys.modules[name] = None`` is not)."""
    if module in sys.modules:
        return sys.modules[module] is not None
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def missing(module: str) -> ImportError:
    """The error for an optional ``module`` (a key of :data:`OPTIONAL`) that is not there."""
    return ImportError(OPTIONAL[module])


def require(module: str) -> None:
    """Raise :func:`missing`'s error unless ``module`` is :func:`available`."""
    if not available(module):
        raise missing(module)
