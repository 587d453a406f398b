"""DEVICE layer: local search (2-opt, relocate, swap) under J(λ) with size bounds."""

from .core import LSArrays, LSState, best_move, local_search, route_lengths, score
from .form import build_ls_arrays, ext_nodes, from_ls, ls_width, to_ls

__all__ = [
    "LSArrays",
    "LSState",
    "best_move",
    "build_ls_arrays",
    "ext_nodes",
    "from_ls",
    "local_search",
    "ls_width",
    "route_lengths",
    "score",
    "to_ls",
]
