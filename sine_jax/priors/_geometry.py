"""Geometry helpers shared by the priors: planar views, sphere vectors, nearest neighbours."""

from __future__ import annotations

import numpy as np

from .. import _stop
from ..problem.instance import Instance, _tsplib_geo_radians, require_coords
from ..problem.problem import Problem

#: Metrics that are non-decreasing functions of the planar Euclidean distance of the coords.
EUCLID_FAMILY = ("euclidean", "ceil", "att")
#: Metrics that are non-decreasing functions of the great-circle angle.
SPHERE_FAMILY = ("geo", "haversine")


def as_instance(obj) -> Instance:
    """The :class:`Instance` of a :class:`Problem`, or ``obj`` itself if it is an Instance."""
    if isinstance(obj, Problem):
        return obj.instance
    if isinstance(obj, Instance):
        return obj
    raise ValueError(f"problem: expected a Problem or an Instance, got {type(obj).__name__}")


def as_problem(obj) -> Problem:
    """``obj`` if it is a :class:`Problem`; an Instance becomes a one-robot free problem."""
    if isinstance(obj, Problem):
        return obj
    if isinstance(obj, Instance):
        return Problem(obj, n_robots=1)
    raise ValueError(f"problem: expected a Problem or an Instance, got {type(obj).__name__}")


def sphere_vectors(inst: Instance) -> np.ndarray:
    """``(n, 3)`` unit vectors of a ``geo`` / ``haversine`` instance (chord order = arc order)."""
    c = require_coords(inst, f"for its {inst.metric} metric")
    if inst.metric == "geo":
        lat, lon = _tsplib_geo_radians(c[:, 0]), _tsplib_geo_radians(c[:, 1])
    else:
        lat, lon = np.radians(c[:, 0]), np.radians(c[:, 1])
    return np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=1)


def planar_coords(inst: Instance) -> np.ndarray | None:
    """``(n, 2)`` planar coordinates for geometric priors (angles, clustering, plots), or None.

    Planar metrics use the coordinates as they are. ``geo`` / ``haversine`` (latitude, longitude)
    are projected equirectangularly around their mean latitude, as (x = east, y = north) in
    degrees of latitude. Explicit weights use their display coordinates when they have some.
    """
    if inst.coords is None:
        return None
    c = np.asarray(inst.coords, dtype=np.float64)
    if inst.metric in SPHERE_FAMILY:
        if inst.metric == "geo":
            lat, lon = np.degrees(_tsplib_geo_radians(c[:, 0])), np.degrees(_tsplib_geo_radians(c[:, 1]))
        else:
            lat, lon = c[:, 0], c[:, 1]
        # Unwrap longitudes around their circular mean so a set straddling ±180° stays compact.
        ref = np.degrees(np.angle(np.exp(1j * np.radians(lon)).mean()))
        dlon = (lon - ref + 180.0) % 360.0 - 180.0
        return np.stack([dlon * np.cos(np.radians(lat.mean())), lat], axis=1)
    return c


def knn(inst: Instance, nodes: np.ndarray, k: int, query: np.ndarray | None = None) -> np.ndarray:
    """The ``k`` nearest ``nodes`` (excluding the query node itself) of each query node.

    Orders by the instance's metric: a KD-tree on the coordinates for coordinate metrics (on 3-D
    unit vectors for the sphere; Minkowski p=1 / p=inf for ``manhattan`` / ``max``), which sorts
    by the real-valued distance, a non-decreasing order of the rounded ``tsplib`` distances too;
    ``argpartition`` on dense rows for explicit weights. Ties are broken by node id for the
    dense path.

    Args:
      inst: the instance.
      nodes: ``(N,)`` candidate node ids.
      k: neighbours per query, clipped to ``N - 1``.
      query: ``(Q,)`` query node ids, a subset of ``nodes`` (default ``nodes``).
    Returns:
      ``(Q, min(k, N - 1))`` int64 node ids, nearest first.
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    query = nodes if query is None else np.asarray(query, dtype=np.int64)
    N = nodes.size
    k = int(min(k, N - 1))
    if k <= 0:
        return np.zeros((query.size, 0), dtype=np.int64)
    if inst.metric == "explicit":
        out = np.empty((query.size, k), dtype=np.int64)
        block = max(1, 2_000_000 // max(N, 1))
        for s in range(0, query.size, block):
            _stop.check()
            q = query[s : s + block]
            d = np.array(inst.pair(q[:, None], nodes[None, :]), dtype=np.float64)
            d[q[:, None] == nodes[None, :]] = np.inf
            if k < N - 1:
                part = np.argpartition(d, k - 1, axis=1)[:, :k]
            else:
                part = np.tile(np.arange(N), (q.size, 1))
                part = part[(q[:, None] != nodes[None, :])].reshape(q.size, N - 1)
            dd = np.take_along_axis(d, part, 1)
            order = np.lexsort((nodes[part], dd), axis=1)
            out[s : s + block] = nodes[np.take_along_axis(part, order, 1)]
        return out
    if inst.metric in SPHERE_FAMILY:
        pts, p = sphere_vectors(inst), 2.0
    else:
        pts = np.asarray(inst.coords, dtype=np.float64)
        p = {"manhattan": 1.0, "max": np.inf}.get(inst.metric, 2.0)
    from scipy.spatial import cKDTree  # deferred: scipy.spatial; a solve that needs no k-d tree skips it

    tree = cKDTree(pts[nodes])
    kk = min(k + 1, N)
    _, idx = tree.query(pts[query], k=kk, p=p)
    idx = nodes[np.asarray(idx).reshape(query.size, kk)]
    # Drop the query itself wherever it appears (duplicates may push it off the first column);
    # rows without it drop their farthest entry. A stable sort keeps distance order.
    is_self = idx == query[:, None]
    is_self[~is_self.any(1), -1] = True
    keep = np.argsort(is_self, axis=1, kind="stable")[:, :k]
    return np.take_along_axis(idx, keep, 1)
