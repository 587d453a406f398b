"""Christofides' tour over the problem's nodes (paper §3.1, the backbone-assisted initial tour).

``T*`` (:func:`~sine_jax.priors.mst`) + a perfect matching ``M`` on the odd-degree vertices
``U`` of ``T*`` + an Euler circuit of the multigraph ``T* ∪ M`` + shortcutting of repeated
vertices. With the *exact* minimum-weight perfect matching (networkx's blossom
``min_weight_matching`` on the complete graph of ``U``) the tour is at most 3/2 of the optimum
on metric instances. The blossom costs roughly ``|U|³``; measured on a 2-core CPU (see
``benchmarks/RESULTS.md``): |U| = 192 (pcb442) 3.7 s, 240 (u574) 10.6 s, 356 (rat783) 32 s,
456 (pr1002) 49 s. So ``matching="auto"`` uses the exact matching up to
:data:`AUTO_EXACT_MAX_ODD` odd vertices and the greedy matching above.

Greedy matching (no 3/2 guarantee): candidate odd–odd pairs are each odd vertex's nearest odd
vertices (:data:`GREEDY_CANDIDATES` of them, or all pairs when few remain); they are sorted by
distance (ties by node ids) and taken greedily when both ends are free; the vertices left over
are matched the same way among themselves, round after round, until none is left.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from .. import _cache, _stop
from ._geometry import as_instance, knn
from .backbone import SpanningTree, mst

#: ``matching="auto"`` uses the exact blossom matching up to this many odd-degree vertices.
AUTO_EXACT_MAX_ODD = 200
#: Nearest odd neighbours per odd vertex used as greedy candidates.
GREEDY_CANDIDATES = 10
#: Below this many unmatched vertices the greedy matching considers all their pairs.
GREEDY_ALL_PAIRS = 1500
MATCHINGS = ("auto", "exact", "greedy")


@dataclass(frozen=True, eq=False)
class ChristofidesTour:
    """A Christofides tour.

    Attributes:
      tour: ``(n_nodes,)`` int64 Hamiltonian cycle (closed implicitly), starting at its smallest
        node id.
      length: cycle length (closing edge included) under the instance's metric.
      matching: ``"exact"`` or ``"greedy"`` — the matching actually used.
      mst_weight: weight of the spanning tree.
      matching_weight: weight of the perfect matching on the odd vertices.
      n_odd: number of odd-degree vertices of the tree.
    """

    tour: np.ndarray  # (n_nodes,)
    length: float
    matching: str
    mst_weight: float
    matching_weight: float
    n_odd: int

    def __repr__(self) -> str:
        return f"ChristofidesTour(n={self.tour.size}, length={self.length:.6g}, matching={self.matching!r})"


def christofides(
    problem, matching: str = "auto", *, nodes=None, tree: SpanningTree | None = None, cache: bool = True
) -> ChristofidesTour:
    """Christofides' tour (MST + perfect matching + Euler circuit + shortcuts), no improvement.

    Args:
      problem: a :class:`~sine_jax.Problem` or an :class:`~sine_jax.Instance`.
      matching: ``"exact"`` (blossom, 3/2-approximation), ``"greedy"``, or ``"auto"`` (exact up
        to :data:`AUTO_EXACT_MAX_ODD` odd vertices, greedy above).
      nodes: optional node subset to tour instead of all nodes.
      tree: a precomputed spanning tree over the same nodes (default :func:`mst`).
      cache: read / write the on-disk cache (:mod:`sine_jax._cache`), when it is on.
    Returns:
      a :class:`ChristofidesTour`.
    """
    if matching not in MATCHINGS:
        raise ValueError(f"matching: expected one of {MATCHINGS}, got {matching!r}")
    inst = as_instance(problem)
    if tree is None:
        tree = mst(inst, nodes=nodes, cache=cache)
    elif nodes is not None and not np.array_equal(np.unique(np.asarray(nodes)), tree.nodes):
        raise ValueError("tree: spans other nodes than `nodes`")
    odd = tree.odd_vertices()
    used = matching
    if matching == "auto":
        used = "exact" if odd.size <= AUTO_EXACT_MAX_ODD else "greedy"

    def compute():
        pairs = _exact_matching(inst, odd) if used == "exact" else greedy_matching(inst, odd)
        tour = _shortcut_euler(tree, pairs)
        return {"tour": tour, "pairs": pairs}

    params = {"matching": used, "tree": _edges_digest(tree.edges), "n_nodes": tree.n_nodes}
    key = _cache.make_key("christofides", inst.content_hash(), **params)
    # small greedy tours are cheaper to recompute than to read; the exact matching is not (its
    # networkx import alone takes 0.2 s)
    out = _cache.arrays(key, compute, cache and (used == "exact" or tree.n_nodes >= 100))
    tour = np.asarray(out["tour"], dtype=np.int64)
    pairs = np.asarray(out["pairs"], dtype=np.int64).reshape(-1, 2)
    tour.setflags(write=False)
    mw = float(inst.pair(pairs[:, 0], pairs[:, 1]).sum()) if len(pairs) else 0.0
    return ChristofidesTour(tour, cycle_length(inst, tour), used, tree.weight, mw, int(odd.size))


def cycle_length(problem, tour) -> float:
    """Length of the closed cycle ``tour`` (closing edge included; 0 for fewer than 2 nodes)."""
    inst = as_instance(problem)
    t = np.asarray(tour, dtype=np.int64)
    if t.size < 2:
        return 0.0
    return float(inst.pair(t, np.roll(t, -1)).sum())


def _edges_digest(edges: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(edges, dtype=np.int64).tobytes()).hexdigest()[:16]


def _exact_matching(inst, odd: np.ndarray) -> np.ndarray:
    """Minimum-weight perfect matching on the complete graph of ``odd`` (networkx blossom)."""
    import networkx as nx  # deferred: networkx (0.15 s), small odd sets only, off the import path

    k = odd.size
    if k == 0:
        return np.zeros((0, 2), dtype=np.int64)
    iu, ju = np.triu_indices(k, 1)
    w = np.asarray(inst.pair(odd[iu], odd[ju]), dtype=np.float64)
    g = nx.Graph()
    g.add_weighted_edges_from(zip(odd[iu].tolist(), odd[ju].tolist(), w.tolist()))
    m = nx.min_weight_matching(g)
    pairs = np.sort(np.array(sorted(tuple(sorted(e)) for e in m), dtype=np.int64).reshape(-1, 2), axis=1)
    if pairs.size != k:
        raise RuntimeError(f"christofides: blossom matched {pairs.size} of {k} odd vertices")
    return pairs


def greedy_matching(problem, odd) -> np.ndarray:
    """Greedy perfect matching of the even-sized node set ``odd`` (documented in the module).

    Args:
      problem: a Problem or Instance (for distances).
      odd: ``(k,)`` node ids, ``k`` even.
    Returns:
      ``(k/2, 2)`` int64 pairs, each row sorted.
    """
    inst = as_instance(problem)
    free = np.unique(np.asarray(odd, dtype=np.int64))
    if free.size % 2:
        raise ValueError(f"odd: a perfect matching needs an even number of nodes, got {free.size}")
    out = []
    while free.size:
        _stop.check()
        if free.size <= GREEDY_ALL_PAIRS:
            iu, ju = np.triu_indices(free.size, 1)
            a, b = free[iu], free[ju]
        else:
            nb = knn(inst, free, GREEDY_CANDIDATES)
            a = np.repeat(free, nb.shape[1])
            b = nb.ravel()
            a, b = np.minimum(a, b), np.maximum(a, b)
            ab = np.unique(np.c_[a, b], axis=0)
            a, b = ab[:, 0], ab[:, 1]
        d = np.asarray(inst.pair(a, b), dtype=np.float64)
        order = np.lexsort((b, a, d))
        taken = {}
        for x, y in zip(a[order].tolist(), b[order].tolist()):
            if x not in taken and y not in taken:
                taken[x] = y
                taken[y] = x
                out.append((x, y))
                if len(taken) == free.size:
                    break
        free = free[[f not in taken for f in free.tolist()]]
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def _shortcut_euler(tree: SpanningTree, pairs: np.ndarray) -> np.ndarray:
    """Euler circuit of ``T ∪ M`` (Hierholzer), then keep first visits; start at min node."""
    nodes = tree.nodes
    if nodes.size <= 2:
        return nodes.copy()
    edges = np.r_[tree.edges, pairs.reshape(-1, 2)]
    n = tree.n
    E = len(edges)
    # Incidence lists as CSR over edge ids: both directions of every multigraph edge.
    ends = np.r_[edges[:, 0], edges[:, 1]]
    eid = np.r_[np.arange(E), np.arange(E)]
    order = np.lexsort((eid, ends))
    ptr = np.searchsorted(ends[order], np.arange(n + 1))
    inc = eid[order].tolist()
    other = np.r_[edges[:, 1], edges[:, 0]][order].tolist()
    ptr = ptr.tolist()
    pos = ptr[:-1].copy()  # next unexplored incidence of each node
    used = [False] * E
    start = int(nodes[0])
    stack = [start]
    circuit: list[int] = []
    while stack:
        if len(circuit) % 65536 == 0:
            _stop.check()
        v = stack[-1]
        p = pos[v]
        end = ptr[v + 1]
        while p < end and used[inc[p]]:
            p += 1
        pos[v] = p
        if p == end:
            circuit.append(stack.pop())
        else:
            used[inc[p]] = True
            stack.append(other[p])
    if len(circuit) != E + 1:
        raise RuntimeError("christofides: T ∪ M is not connected and Eulerian")
    circuit.reverse()
    seen = np.zeros(n, dtype=bool)
    tour = []
    for v in circuit:
        if not seen[v]:
            seen[v] = True
            tour.append(v)
    return np.asarray(tour, dtype=np.int64)
