"""HOST layer: structural priors (numpy / scipy / networkx only, never jax).

* :func:`mst` — the backbone ``T*`` (Kruskal), :class:`SpanningTree`;
* :func:`christofides` — MST + perfect matching + Euler circuit + shortcuts, :class:`ChristofidesTour`;
* :func:`backbone_log_bias`, :func:`restricted_backbone`, :func:`tour_edges`, :func:`shortcut_tour`;
* :func:`partition` — ``angle`` / ``kmeans`` / ``mst`` target subsets, :func:`balanced_sizes`;
* :func:`candidates` — nearest-neighbour lists.

MSTs and Christofides tours are kept in the on-disk cache once :func:`sine_jax.configure` turns
it on (:mod:`sine_jax._cache`). Plots: :func:`sine_jax.plotting.plot_partition`.
"""

from .assignment import balanced_assignment
from .backbone import DENSE_MST_MAX, SpanningTree, mst
from .bias import backbone_log_bias, restricted_backbone, shortcut_tour, tour_edges
from .initial_tour import AUTO_EXACT_MAX_ODD, ChristofidesTour, christofides, cycle_length, greedy_matching
from .neighbors import candidates
from .partitions import balanced_sizes, partition

__all__ = [
    "AUTO_EXACT_MAX_ODD",
    "DENSE_MST_MAX",
    "ChristofidesTour",
    "SpanningTree",
    "backbone_log_bias",
    "balanced_assignment",
    "balanced_sizes",
    "candidates",
    "christofides",
    "cycle_length",
    "greedy_matching",
    "mst",
    "partition",
    "restricted_backbone",
    "shortcut_tour",
    "tour_edges",
]
