"""Dense bias and edge-indicator matrices handed to the device, and tour restriction.

* ``log ψ`` (paper eq. ψ): ``ψ_ij = ω`` on backbone edges ``(i, j) ∈ T*``, ``1`` elsewhere, so
  ``log ψ`` is ``log ω`` on the backbone and ``0`` elsewhere; the colony adds ``γ·log ψ`` to its
  logits.
* ``B_k = T* ∩ (V_k × V_k)`` (paper, pheromone update): backbone edges inside one robot's subset,
  where deposits are multiplied by ``1 + κ``.
"""

from __future__ import annotations

import numpy as np

from ..problem.instance import MAX_DENSE_NODES
from .backbone import SpanningTree, mst


def _tree(obj) -> SpanningTree:
    return obj if isinstance(obj, SpanningTree) else mst(obj)


def _check_dense(n: int) -> None:
    if n > MAX_DENSE_NODES:
        raise ValueError(f"n: {n} nodes exceed the dense-matrix limit {MAX_DENSE_NODES}")


def backbone_log_bias(problem, omega: float) -> np.ndarray:
    """``log ψ``: ``log ω`` on backbone (MST) edges, ``0`` elsewhere.

    Args:
      problem: a Problem or Instance (its :func:`mst` is used) or a :class:`SpanningTree`.
      omega: backbone bias ``ω > 0`` (the paper uses ``ω ≥ 1``; ``ω < 1`` penalises the backbone).
    Returns:
      ``(n, n)`` float32, symmetric, zero diagonal.
    """
    if not np.isfinite(omega) or omega <= 0:
        raise ValueError(f"omega: must be a finite number > 0, got {omega!r}")
    t = _tree(problem)
    _check_dense(t.n)
    out = np.zeros((t.n, t.n), dtype=np.float32)
    lw = np.float32(np.log(omega))
    out[t.edges[:, 0], t.edges[:, 1]] = lw
    out[t.edges[:, 1], t.edges[:, 0]] = lw
    return out


def restricted_backbone(tree, labels, robot_depots=None) -> np.ndarray:
    """Backbone edges with both ends in the same subset: ``⋃_k T* ∩ (V_k × V_k)``.

    Args:
      tree: a :class:`SpanningTree` (or a Problem / Instance, whose :func:`mst` is used).
      labels: ``(n,)`` int subset of every node, ``-1`` for nodes in no subset (depots).
      robot_depots: optional ``(m,)`` depot node of each robot; then a backbone edge between
        robot ``k``'s depot and a node labelled ``k`` counts as inside ``V_k`` too (a robot's
        route uses its depot). Default: depot edges are never included.
    Returns:
      ``(n, n)`` symmetric boolean matrix.
    """
    t = _tree(tree)
    lab = np.asarray(labels, dtype=np.int64)
    if lab.shape != (t.n,):
        raise ValueError(f"labels: expected shape ({t.n},), got {lab.shape}")
    _check_dense(t.n)
    i, j = t.edges[:, 0], t.edges[:, 1]
    keep = (lab[i] == lab[j]) & (lab[i] >= 0)
    if robot_depots is not None:
        dep = np.asarray(robot_depots, dtype=np.int64).reshape(-1)
        for a, b in ((i, j), (j, i)):
            lb = lab[b]
            ok = lb >= 0
            keep |= ok & (dep[np.clip(lb, 0, len(dep) - 1)] == a) & (lb < len(dep))
    out = np.zeros((t.n, t.n), dtype=bool)
    out[i[keep], j[keep]] = True
    out[j[keep], i[keep]] = True
    return out


def tour_edges(tour, n: int) -> np.ndarray:
    """Symmetric ``(n, n)`` boolean indicator of the edges of the closed cycle ``tour``.

    A cycle of 2 nodes has one edge, of 0 or 1 node none.
    """
    t = np.asarray(tour, dtype=np.int64).reshape(-1)
    _check_dense(n)
    if t.size and (t.min() < 0 or t.max() >= n):
        raise ValueError(f"tour: node ids must lie in [0, {n})")
    out = np.zeros((n, n), dtype=bool)
    if t.size >= 2:
        nxt = np.roll(t, -1)
        out[t, nxt] = True
        out[nxt, t] = True
    return out


def shortcut_tour(tour, nodes) -> np.ndarray:
    """The cycle ``tour`` restricted to ``nodes``, in tour order (shortcutting the others).

    Args:
      tour: ``(L,)`` node ids of a cycle (e.g. :attr:`ChristofidesTour.tour`).
      nodes: node ids to keep; every one must appear in ``tour``.
    Returns:
      ``(len(unique(nodes)),)`` int64 node ids in the order they appear in ``tour``.
    """
    t = np.asarray(tour, dtype=np.int64).reshape(-1)
    keep = np.unique(np.asarray(nodes, dtype=np.int64).reshape(-1))
    mask = np.isin(t, keep)
    out = t[mask]
    if out.size != keep.size:
        missing = np.setdiff1d(keep, t)
        raise ValueError(f"nodes: {missing.size} node(s) not on the tour, e.g. {missing[:5].tolist()}")
    return out
