"""The structural backbone: a minimum spanning tree ``T*`` over the problem's nodes (paper §3.1).

Kruskal via :func:`scipy.sparse.csgraph.minimum_spanning_tree`:

* ``dense`` (``n <= DENSE_MST_MAX`` or explicit weights): on the full distance matrix;
* ``delaunay`` (coordinate instances above that size): on the Delaunay triangulation of the
  distinct points. The Euclidean MST is a subgraph of the Delaunay triangulation, and the MST of a
  non-decreasing transform of the weights (``tsplib`` rounding, ``ceil``, ``att``) can be taken
  to be the same tree, so the result is an exact MST without ``n²`` memory. ``geo`` / ``haversine``
  triangulate a stereographic projection of the 3-D unit vectors (circle-preserving, so it gives
  the spherical Delaunay graph) when the points fit in an open hemisphere, else their convex hull:
  exact too.
  ``manhattan`` / ``max`` use the planar Delaunay graph united with 16 nearest neighbours under
  the metric: a spanning tree, very close to minimal but not certified (``exact=False``).

Scipy drops zero entries of sparse graphs, so duplicate points would be disconnected: the dense
path replaces zero off-diagonal distances by a tiny epsilon (below every positive distance, so
Kruskal's order is unchanged), and the sparse path merges duplicates before triangulating and
hangs each copy on its representative. :attr:`SpanningTree.weight` always sums the instance's
real distances of the chosen edges.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import minimum_spanning_tree

from .. import _cache
from ..problem.instance import MAX_DENSE_NODES
from ._geometry import EUCLID_FAMILY, SPHERE_FAMILY, as_instance, sphere_vectors

#: Above this many spanned nodes, coordinate instances use the sparse (Delaunay) path.
DENSE_MST_MAX = 5000
METHODS = ("auto", "dense", "sparse")


@dataclass(frozen=True, eq=False)
class SpanningTree:
    """A spanning tree over ``nodes`` (a subset of ``0..n-1``), with adjacency helpers.

    Attributes:
      edges: ``(len(nodes) - 1, 2)`` int64 node ids, ``i < j`` in each row, rows sorted.
      weight: total length of the edges under the instance's metric.
      n: number of nodes of the instance (the side of :attr:`matrix`).
      nodes: ``(n_nodes,)`` sorted node ids the tree spans (all nodes for :func:`mst`).
      method: how it was computed: ``dense``, ``delaunay``, ``hull``, ``knn`` or ``line``.
      exact: whether the tree is certified minimal (False only for the ``knn`` path).
    """

    edges: np.ndarray  # (n_nodes - 1, 2)
    weight: float
    n: int
    nodes: np.ndarray  # (n_nodes,)
    method: str = "dense"
    exact: bool = True

    @property
    def n_nodes(self) -> int:
        """Number of spanned nodes."""
        return int(self.nodes.size)

    @functools.cached_property
    def matrix(self) -> np.ndarray:
        """``(n, n)`` symmetric boolean edge indicator (built on first use)."""
        m = np.zeros((self.n, self.n), dtype=bool)
        m[self.edges[:, 0], self.edges[:, 1]] = True
        m[self.edges[:, 1], self.edges[:, 0]] = True
        m.setflags(write=False)
        return m

    @functools.cached_property
    def adjacency(self) -> sparse.csr_matrix:
        """``(n, n)`` symmetric sparse adjacency (CSR, int8 ones) — O(n) memory."""
        i, j = self.edges[:, 0], self.edges[:, 1]
        data = np.ones(2 * len(i), dtype=np.int8)
        return sparse.csr_matrix((data, (np.r_[i, j], np.r_[j, i])), shape=(self.n, self.n))

    @functools.cached_property
    def degree(self) -> np.ndarray:
        """``(n,)`` int64 tree degree of every node (0 outside :attr:`nodes`)."""
        return np.bincount(self.edges.ravel(), minlength=self.n).astype(np.int64)

    def neighbors(self, i: int) -> np.ndarray:
        """Sorted tree neighbours of node ``i``."""
        a = self.adjacency
        return np.sort(a.indices[a.indptr[i] : a.indptr[i + 1]]).astype(np.int64)

    def adjacency_list(self) -> list[np.ndarray]:
        """Tree neighbours of every node ``0..n-1`` (empty arrays outside :attr:`nodes`)."""
        a = self.adjacency
        return [np.sort(a.indices[a.indptr[i] : a.indptr[i + 1]]).astype(np.int64) for i in range(self.n)]

    def odd_vertices(self) -> np.ndarray:
        """Sorted nodes of odd tree degree (Christofides' set ``U``)."""
        return np.flatnonzero(self.degree % 2 == 1)

    def to_networkx(self, instance=None):
        """A ``networkx.Graph`` of the tree (edge ``weight`` from ``instance`` when given)."""
        import networkx as nx  # deferred: networkx (0.15 s), off the solve's import path

        g = nx.Graph()
        g.add_nodes_from(self.nodes.tolist())
        if instance is None:
            g.add_edges_from(self.edges.tolist())
        else:
            w = as_instance(instance).pair(self.edges[:, 0], self.edges[:, 1])
            g.add_weighted_edges_from(zip(self.edges[:, 0].tolist(), self.edges[:, 1].tolist(), w.tolist()))
        return g

    def __repr__(self) -> str:
        return f"SpanningTree(n_nodes={self.n_nodes}, weight={self.weight:.6g}, method={self.method!r})"


def mst(problem, *, nodes=None, method: str = "auto", cache: bool = True) -> SpanningTree:
    """Minimum spanning tree (Kruskal) over all of the problem's nodes, targets and depots.

    Args:
      problem: a :class:`~sine_jax.Problem` or an :class:`~sine_jax.Instance`.
      nodes: optional subset of node ids to span instead (e.g. ``problem.targets``).
      method: ``"auto"`` (dense up to :data:`DENSE_MST_MAX` nodes, sparse above for coordinate
        metrics), ``"dense"`` or ``"sparse"``.
      cache: read / write the on-disk cache (:mod:`sine_jax._cache`), when it is on.
    Returns:
      a :class:`SpanningTree`.
    """
    inst = as_instance(problem)
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    sub = _as_nodes(nodes, inst.n)
    if method == "auto":
        dense = inst.metric == "explicit" or sub.size <= DENSE_MST_MAX
        method = "dense" if dense else "sparse"
    if method == "sparse" and inst.metric == "explicit":
        raise ValueError("method: 'sparse' needs coordinates; explicit weights use 'dense'")

    def compute():
        edges, how, exact = (_dense_edges if method == "dense" else _sparse_edges)(inst, sub)
        return {"edges": edges, "method": np.array(how), "exact": np.array(exact)}

    params = {"method": method}
    if nodes is not None:
        params["nodes"] = hashlib.sha256(sub.tobytes()).hexdigest()[:16]
    # Small trees are cheaper to recompute than to read.
    use = cache and sub.size >= 200
    key = _cache.make_key("mst", inst.content_hash(), **params)
    out = _cache.arrays(key, compute, use)
    edges = np.asarray(out["edges"], dtype=np.int64).reshape(-1, 2)
    weight = float(inst.pair(edges[:, 0], edges[:, 1]).sum()) if len(edges) else 0.0
    edges.setflags(write=False)
    sub.setflags(write=False)
    return SpanningTree(edges, weight, inst.n, sub, str(out["method"]), bool(out["exact"]))


def _as_nodes(nodes, n: int) -> np.ndarray:
    if nodes is None:
        return np.arange(n, dtype=np.int64)
    sub = np.unique(np.asarray(nodes, dtype=np.int64))
    if sub.size == 0:
        raise ValueError("nodes: empty node set")
    if sub[0] < 0 or sub[-1] >= n:
        raise ValueError(f"nodes: ids must lie in [0, {n}), got {sub[0]}..{sub[-1]}")
    return sub


def _canonical(edges: np.ndarray) -> np.ndarray:
    e = np.sort(np.asarray(edges, dtype=np.int64).reshape(-1, 2), axis=1)
    return e[np.lexsort((e[:, 1], e[:, 0]))]


def _positive(w: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``w`` with zeros replaced by an epsilon below every positive entry of ``reference``."""
    pos = reference[reference > 0]
    eps = float(pos.min()) * 1e-6 if pos.size else 1.0
    return np.where(w > 0, w, eps)


def _dense_edges(inst, sub: np.ndarray):
    N = sub.size
    if N == 1:
        return np.zeros((0, 2), dtype=np.int64), "dense", True
    if N > MAX_DENSE_NODES:
        raise ValueError(f"nodes: {N} nodes exceed the dense limit {MAX_DENSE_NODES}; use method='sparse'")
    if inst.n == N:
        d = np.array(inst.dist)
    else:
        d = np.array(inst.pair(sub[:, None], sub[None, :]), dtype=np.float64)
    w = _positive(d, d)
    np.fill_diagonal(w, 0.0)
    t = minimum_spanning_tree(w).tocoo()
    return _canonical(sub[np.c_[t.row, t.col]]), "dense", True


def _sparse_edges(inst, sub: np.ndarray):
    N = sub.size
    if N == 1:
        return np.zeros((0, 2), dtype=np.int64), "dense", True
    if inst.metric in SPHERE_FAMILY:
        pts = sphere_vectors(inst)[sub]
    else:
        pts = np.asarray(inst.coords, dtype=np.float64)[sub]
    # Merge duplicate points: triangulate the distinct ones, hang copies on their representative.
    uniq, first, inverse = np.unique(pts, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    rep = first  # local index of each distinct point's representative
    dup_local = np.flatnonzero(rep[inverse] != np.arange(N))
    dup_edges = np.c_[rep[inverse[dup_local]], dup_local]
    U = uniq.shape[0]
    exact = True
    if U == 1:
        cand, how = np.zeros((0, 2), dtype=np.int64), "line"
    elif U <= 3:
        cand, how = np.array([(a, b) for a in range(U) for b in range(a + 1, U)]), "line"
    else:
        cand, how, exact = _candidate_graph(inst.metric, uniq)
        if not exact:
            # Fallback graphs need not be connected; a chain through the sorted points makes sure.
            order = np.lexsort(uniq.T[::-1])
            cand = np.unique(np.r_[cand, np.sort(np.c_[order[:-1], order[1:]], axis=1)], axis=0)
    if len(cand):
        a, b = rep[cand[:, 0]], rep[cand[:, 1]]
        w = np.asarray(inst.pair(sub[a], sub[b]), dtype=np.float64)
        w = _positive(w, w)
        g = sparse.coo_matrix((w, (cand[:, 0], cand[:, 1])), shape=(U, U)).tocsr()
        t = minimum_spanning_tree(g).tocoo()
        if t.nnz != U - 1:  # a disconnected candidate graph would be a bug: fail loudly
            raise RuntimeError(f"mst: candidate graph of {U} points is disconnected ({t.nnz} tree edges)")
        tree_local = np.c_[rep[t.row], rep[t.col]]
    else:
        tree_local = np.zeros((0, 2), dtype=np.int64)
    local = np.r_[tree_local.reshape(-1, 2), dup_edges.reshape(-1, 2)]
    return _canonical(sub[local]), how, exact


def _candidate_graph(metric: str, pts: np.ndarray):
    """Edges (over distinct points) containing a minimum spanning tree; method; exactness."""
    if metric in SPHERE_FAMILY:
        # Chord order = arc order, and the chord MST is a subgraph of the spherical Delaunay
        # triangulation. Inside an open hemisphere, a stereographic projection from the antipode
        # of the centre keeps circles circles (and MST edges are Gabriel edges whose diametral
        # caps avoid the pole), so the planar Delaunay graph of the projection contains the MST.
        c = pts.mean(0)
        norm = float(np.linalg.norm(c))
        dots = pts @ (c / norm) if norm > 0 else None
        if dots is not None and dots.min() > 1e-9:
            c = c / norm
            e1 = np.cross(c, [1.0, 0.0, 0.0] if abs(c[0]) < 0.9 else [0.0, 1.0, 0.0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(c, e1)
            proj = np.stack([pts @ e1, pts @ e2], axis=1) / (1.0 + dots)[:, None]
            return _planar_graph(proj, lambda: _knn_edges("sphere", pts), True)
        from scipy.spatial import ConvexHull, QhullError  # deferred: scipy.spatial, large instances only

        try:
            hull = ConvexHull(pts)
            if len(hull.vertices) == len(pts):
                return _simplex_edges(hull.simplices), "hull", True
        except (QhullError, ValueError):
            pass
        return _knn_edges("sphere", pts), "knn", False
    return _planar_graph(pts, lambda: _knn_edges(metric, pts), metric in EUCLID_FAMILY)


def _planar_graph(pts: np.ndarray, knn_edges, exact_metric: bool):
    """Delaunay edges of distinct planar points (exact for the Euclidean family), with fallbacks.

    Collinear points give the chain along the line (exact for every metric considered here);
    Qhull precision trouble (points it drops) or a non-Euclidean metric add nearest-neighbour
    edges and mark the result inexact.
    """
    from scipy.spatial import Delaunay, QhullError  # deferred: scipy.spatial, large instances only

    try:
        tri = Delaunay(pts)
        dl = _simplex_edges(tri.simplices)
        dropped = len(getattr(tri, "coplanar", [])) > 0
    except (QhullError, ValueError):
        centred = pts - pts.mean(0)
        _, s, vt = np.linalg.svd(centred, full_matrices=False)
        if s[1] <= 1e-12 * max(s[0], 1e-300):
            order = np.argsort(centred @ vt[0], kind="stable")
            return np.c_[order[:-1], order[1:]], "line", True
        dl = _simplex_edges(Delaunay(pts, qhull_options="QJ").simplices)
        dropped = True
    if exact_metric and not dropped:
        return dl, "delaunay", True
    e = np.unique(np.r_[dl, knn_edges()], axis=0)
    return e, "knn", False


def _simplex_edges(simplices: np.ndarray) -> np.ndarray:
    s = np.asarray(simplices, dtype=np.int64)
    e = np.concatenate([s[:, [a, b]] for a in range(s.shape[1]) for b in range(a + 1, s.shape[1])])
    return np.unique(np.sort(e, axis=1), axis=0)


def _knn_edges(metric: str, pts: np.ndarray, k: int = 16) -> np.ndarray:
    """Sorted unique ``(i, j)``, ``i < j``, pairs joining each point to its ``k`` nearest."""
    from scipy.spatial import cKDTree  # deferred: scipy.spatial, large instances only

    p = {"manhattan": 1.0, "max": np.inf}.get(metric, 2.0)
    kk = min(k + 1, len(pts))
    _, nb = cKDTree(pts).query(pts, k=kk, p=p)
    e = np.c_[np.repeat(np.arange(len(pts)), kk), np.asarray(nb).reshape(-1)]
    e = np.unique(np.sort(e, axis=1), axis=0)
    return e[e[:, 0] != e[:, 1]]
