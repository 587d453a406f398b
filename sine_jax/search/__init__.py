"""DEVICE layer: the search engine every algorithm runs on — the engine :class:`Spec`, the
best-so-far (:func:`keep_best`), the chunked scan (:func:`masked_scan`) and the colony driver
(:mod:`.colony`: one iteration, a chunk of them). Pure functions of explicit inputs; the
pheromone rules and the local search are handed in by the algorithm through the Spec.
"""

from .scan import masked_scan
from .spec import LocalSearch, Spec
from .state import keep_best

__all__ = ["LocalSearch", "Spec", "keep_best", "masked_scan"]
