"""The trade-off front between total travel and the longest route (:mod:`.model`: the data;
:mod:`.search`: :func:`front`, the batched λ / ε search)."""

from .model import Front, FrontPoint, as_xy, non_dominated
from .search import METHODS, front

__all__ = ["METHODS", "Front", "FrontPoint", "as_xy", "front", "non_dominated"]
