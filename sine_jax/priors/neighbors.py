"""Nearest-neighbour candidate lists (optionally united with the backbone neighbours)."""

from __future__ import annotations

import numpy as np

from ._geometry import as_instance, knn
from .backbone import SpanningTree, mst


def candidates(
    problem, k: int = 20, include_backbone: bool = False, tree: SpanningTree | None = None
) -> np.ndarray:
    """The ``k`` nearest other nodes of every node, nearest first.

    Coordinate metrics use a KD-tree (3-D unit vectors for ``geo`` / ``haversine``, Minkowski
    ``p = 1`` / ``inf`` for ``manhattan`` / ``max``); its order is by real-valued distance, which
    is a valid nearest-first order of the rounded ``tsplib`` distances too. Explicit weights use
    ``argpartition`` on dense rows (ties by node id).

    Args:
      problem: a Problem or Instance.
      k: neighbours per node, clipped to ``n - 1``.
      include_backbone: also list each node's MST neighbours that are not already among its
        ``k`` nearest (after them, nearest first); rows are padded with ``-1`` to the widest.
      tree: the spanning tree to use with ``include_backbone`` (default :func:`mst`).
    Returns:
      ``(n, k')`` int32 node ids, ``k' = min(k, n - 1)`` (plus the extra backbone columns).
    """
    inst = as_instance(problem)
    if isinstance(k, bool) or int(k) != k or k < 1:
        raise ValueError(f"k: must be a positive integer, got {k!r}")
    nodes = np.arange(inst.n, dtype=np.int64)
    nb = knn(inst, nodes, int(k))
    if not include_backbone:
        return nb.astype(np.int32)
    t = tree if tree is not None else mst(inst)
    adj = t.adjacency
    extras = []
    for i in range(inst.n):
        tn = adj.indices[adj.indptr[i] : adj.indptr[i + 1]]
        tn = tn[~np.isin(tn, nb[i])]
        if tn.size > 1:
            d = inst.pair(np.full(tn.size, i), tn)
            tn = tn[np.lexsort((tn, d))]
        extras.append(tn)
    width = max((e.size for e in extras), default=0)
    out = np.full((inst.n, nb.shape[1] + width), -1, dtype=np.int32)
    out[:, : nb.shape[1]] = nb
    for i, e in enumerate(extras):
        out[i, nb.shape[1] : nb.shape[1] + e.size] = e
    return out
