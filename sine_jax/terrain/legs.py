"""The legs of a terrain instance: the shortest paths between its points (Dijkstra on the grid
graph of the traversable cells) and the polyline of every leg (:class:`TerrainLegs`)."""

from __future__ import annotations

from collections import OrderedDict
from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse.csgraph import dijkstra

from .. import _stop
from ._points import _listing

if TYPE_CHECKING:
    from . import Terrain

#: Bytes of shortest-path predecessors an instance keeps for its legs; above this they are
#: recomputed per source on demand.
PRED_BYTES = 256 * 2**20
#: Bytes of distance rows one Dijkstra batch holds.
BATCH_BYTES = 128 * 2**20


def shortest_paths(terrain: Terrain, p, r, c, who) -> tuple[np.ndarray, TerrainLegs]:
    """The ``(n, n)`` point distances and their legs (Dijkstra from each distinct cell)."""
    legs = TerrainLegs(terrain, p, r, c)
    g, nodes = legs.g, legs.node  # graph node of each point
    src, inv = np.unique(nodes, return_inverse=True)
    n_g = g.shape[0]
    keep_pred = len(src) * n_g <= PRED_BYTES
    pred = np.empty((len(src), n_g), dtype=np.uint8) if keep_pred else None
    cell_d = np.empty((len(src), len(src)))
    batch = max(1, BATCH_BYTES // max(12 * n_g, 1))
    for s in range(0, len(src), batch):
        _stop.check()
        d, pr = dijkstra(g, directed=True, indices=src[s : s + batch], return_predecessors=True)
        cell_d[s : s + batch] = d[:, src]
        if pred is not None:
            pred[s : s + batch] = legs.codes(pr)
    d = legs.offset[:, None] + cell_d[inv][:, inv] + legs.offset[None, :]
    same = inv[:, None] == inv[None, :]
    if same.any():  # two points in one cell: the straight segment
        si, sj = np.nonzero(same)
        d[si, sj] = terrain._step(legs.points[si], legs.points[sj]) * legs.cell_cost[si]
    if not np.isfinite(d).all():
        # reachability is an equivalence: group the points by the first point each reaches
        group = np.argmax(np.isfinite(d), axis=1)
        first, size = np.unique(group, return_counts=True)
        main = int(first[np.argmax(size)])  # the largest group (ties: the earliest point's)
        cut = np.flatnonzero(group != main)
        k = len(first) - 1
        raise ValueError(
            f"points: {_listing(cut, who)} cannot be reached from {who(main)}: no path through "
            f"traversable cells joins {'it' if len(cut) == 1 else 'them'} to the "
            f"{int(size.max())} point{'s' if size.max() > 1 else ''} of the largest connected group "
            f"({k} other region{'s' if k > 1 else ''}, e.g. an island; Terrain.point_regions() "
            f"labels each point's region, Terrain.largest_region() keeps only the largest)"
        )
    d = np.minimum(d, d.T)  # the graph is symmetric; this removes rounding differences
    np.fill_diagonal(d, 0.0)
    if pred is not None:
        legs.keep(src, pred)
    return d, legs


class TerrainLegs:
    """The shortest path of every leg of a terrain instance (its :attr:`Instance.legs`).

    ``legs(i, j)`` is the ``(p, 2)`` polyline from point ``i`` to point ``j``: the point, the
    centres of the cells the path passes, the other point (two points in one cell: the
    straight segment). Paths come from Dijkstra predecessors, one byte per cell and source
    (the direction to the predecessor) — those of the metric's own run while they fit
    :data:`PRED_BYTES`, else one single-source run per start point on demand (the most recent
    kept) — so the object stays small and picklable.
    """

    def __init__(self, terrain: Terrain, points: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> None:
        self.terrain = terrain
        self.g, cell_node = terrain.graph()
        self.points = np.asarray(points, dtype=np.float64)
        self.node = cell_node[rows, cols]
        rr, cc = np.nonzero(terrain.passable)  # graph node -> row, column
        self.centre = terrain.centres(rr, cc)  # (graph nodes, 2)
        # Cells numbered row by row in a grid one cell wider on each side, so that the 8
        # neighbour offsets (±1, ±w, ±w ± 1) are distinct and never wrap round a row.
        nr, nc = terrain.shape
        w = nc + 2
        self._flat = (rr + 1) * w + cc + 1  # graph node -> padded cell
        self._cell = np.full((nr + 2) * w, -1, dtype=np.int64)  # padded cell -> graph node
        self._cell[self._flat] = np.arange(len(rr))
        self._step_of = [(code // 3 - 1) * w + code % 3 - 1 for code in range(9)]
        self._code_of = np.full(2 * w + 3, 4, dtype=np.uint8)  # padded offset + w + 1 -> code
        self._code_of[np.asarray(self._step_of) + w + 1] = np.arange(9)
        self.cell_cost = terrain.cost[rows, cols]
        self.offset = terrain._step(self.points, self.centre[self.node]) * self.cell_cost
        self._src: dict[int, int] = {}
        self._pred: np.ndarray | None = None
        self._lazy: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lazy_max = max(1, PRED_BYTES // max(self.g.shape[0], 1))

    def codes(self, pred: np.ndarray) -> np.ndarray:
        """Dijkstra predecessors (graph nodes, negative: none) as uint8 directions
        ``3·(dr + 1) + (dc + 1)`` from each cell to its predecessor (4: none)."""
        pred = np.atleast_2d(pred)
        w1 = (len(self._code_of) - 1) // 2  # w + 1
        to = self._flat[np.maximum(pred, 0)] - self._flat[None, :] + w1
        out = self._code_of[np.clip(to, 0, 2 * w1)]
        out[pred < 0] = 4
        return out

    def keep(self, sources: np.ndarray, codes: np.ndarray) -> None:
        """Keep the predecessor directions ``codes`` (:meth:`codes`) of graph nodes ``sources``."""
        self._src = {int(s): k for k, s in enumerate(sources)}
        self._pred = codes

    def _tree(self, s: int) -> np.ndarray:
        if self._pred is not None and s in self._src:
            return self._pred[self._src[s]]
        if s in self._lazy:
            self._lazy.move_to_end(s)
            return self._lazy[s]
        _, pr = dijkstra(self.g, directed=True, indices=s, return_predecessors=True)
        tree = self._lazy[s] = self.codes(pr)[0]
        if len(self._lazy) > self._lazy_max:
            self._lazy.popitem(last=False)
        return tree

    def cells(self, i: int, j: int) -> np.ndarray:
        """Graph nodes (cells) of the path from point ``i``'s cell to point ``j``'s, in order."""
        a, b = int(self.node[i]), int(self.node[j])
        tree, cell, step = self._tree(a).data, self._cell.data, self._step_of  # memoryviews: fast scalars
        v, g = b, int(self._flat[b])
        path = [b]
        while v != a:
            code = tree[v]
            if code == 4:
                raise ValueError(f"legs: no path from point {i} to point {j}")
            g += step[code]
            v = cell[g]
            path.append(v)
        return np.asarray(path[::-1], dtype=np.int64)

    def __call__(self, i: int, j: int) -> np.ndarray:
        p = self.points
        if self.node[i] == self.node[j]:
            return p[[i, j]].copy()
        mid = self.centre[self.cells(i, j)]
        head = p[i : i + 1] if not np.array_equal(p[i], mid[0]) else p[:0]  # a point at its centre: once
        tail = p[j : j + 1] if not np.array_equal(p[j], mid[-1]) else p[:0]
        return np.concatenate([head, mid, tail])

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_lazy"] = OrderedDict()  # a cache, rebuilt on demand
        return state
