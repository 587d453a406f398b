"""The trade-off front between total travel and the longest route (:mod:`.model`: the data,
its quality indicators and its JSON file; :mod:`.search`: :func:`front`, the batched λ / ε
search; :mod:`.html`: the explorer page)."""

from .html import write_front_html
from .model import (
    Front,
    FrontPoint,
    as_xy,
    epsilon_additive,
    epsilon_multiplicative,
    hypervolume,
    non_dominated,
    read_front_json,
    reference_point,
)
from .search import METHODS, front

__all__ = [
    "METHODS",
    "Front",
    "FrontPoint",
    "as_xy",
    "epsilon_additive",
    "epsilon_multiplicative",
    "front",
    "hypervolume",
    "non_dominated",
    "read_front_json",
    "reference_point",
    "write_front_html",
]
