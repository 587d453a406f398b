"""Distances on the host for the layout: block rows in time units, pair distances, the
choice between a distance matrix and distances from coordinates (:func:`use_points`,
:func:`point_distances`), nearest slots from a k-d tree and the nearest-neighbour reference
lengths."""

from __future__ import annotations

import numpy as np

from .. import _device, _stop
from ..metric import PointDistances
from ..priors._geometry import knn
from ..problem.problem import Problem, slot_distance_rows
from .slots import Layout

#: Above this many distance entries (``m·W²`` for a colony's blocks, ``N²`` for the local
#: search's form) the distances are computed on device from the slots' coordinates
#: (:class:`~sine_jax.metric.PointDistances`) wherever the metric allows it
#: (:func:`point_kind`): 2²⁶ entries, 256 MB in float32. rl11849 with one robot has 151 M,
#: 100 000 targets on 8 robots 1.25 G (colony) and 10 G (local search).
POINT_MIN_ENTRIES = 1 << 26


def point_kind(problem: Problem) -> str | None:
    """The :data:`~sine_jax.metric.KINDS` entry that computes ``problem``'s distances on device,
    or ``None`` where only a matrix can: explicit weights, terrain legs, the spherical and ATT
    metrics, and routes that do not return to their start (an end node other than the start
    makes the depot slot's column differ from its own coordinates), and dwell times (folded
    into the legs by :func:`~sine_jax.problem.problem.slot_distances`)."""
    inst = problem.instance
    if problem.service is not None:
        return None
    if inst.coords is None or inst.weights is not None or getattr(inst, "legs", None) is not None:
        return None
    if inst.metric not in ("euclidean", "ceil", "manhattan", "max") or not problem.closed:
        return None
    tsplib = inst.rounding == "tsplib"
    if inst.metric == "ceil":
        return "ceil" if tsplib else "euclidean"
    return inst.metric + ("-nint" if tsplib else "")


def use_points(problem: Problem, entries: int, points: bool | str = "auto") -> bool:
    """Whether distances of ``entries`` matrix entries are computed from coordinates:
    ``points="auto"`` above :data:`POINT_MIN_ENTRIES` where :func:`point_kind` allows it;
    ``True`` requires that it does; ``False`` never."""
    if points not in ("auto", True, False):
        raise ValueError(f"points: must be 'auto', True or False, got {points!r}")
    kind = point_kind(problem)
    if points is True and kind is None:
        raise ValueError(
            f"points: distances from coordinates need a planar metric (euclidean, ceil, manhattan, "
            f"max) on closed routes, got metric {problem.instance.metric!r}, ends {problem.ends!r}"
        )
    if points == "auto":
        return kind is not None and int(entries) > POINT_MIN_ENTRIES
    return bool(points)


def point_distances(problem: Problem, members: np.ndarray, scale) -> PointDistances:
    """:class:`~sine_jax.metric.PointDistances` of slots standing for ``members``
    (``(*lead, N)`` node ids, ``-1`` padding), ``scale`` a ``lead``-shaped factor (``1 / speed``).
    Coordinates are shifted to start at 0 before the float32 cast (less rounding)."""
    c = np.asarray(problem.instance.coords, dtype=np.float64)
    c = c - c.min(axis=0)
    members = np.asarray(members)
    xy = np.where(members[..., None] >= 0, c[np.maximum(members, 0)], 0.0)
    return PointDistances(
        xy=_device.put(xy, np.float32),
        valid=_device.put(members >= 0),
        scale=_device.put(scale, np.float32),
        kind=point_kind(problem) or "euclidean",
    )


def pair_rows(problem: Problem, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """float64 distances between nodes ``a`` and ``b`` (broadcast; ``-1``: padding, 0)."""
    ok = (a >= 0) & (b >= 0)
    d = np.asarray(problem.instance.pair(np.maximum(a, 0), np.maximum(b, 0)), dtype=np.float64)
    return np.where(ok, d, 0.0)


def nearest_slots(problem: Problem, nodes: np.ndarray):
    """``nearest(t, q, k)`` over slots standing for ``nodes`` (``(N,)`` node ids): for each slot
    of ``q``, the ``k`` nearest slots of ``t`` (never itself), nearest first by the metric,
    ties by slot — the order a sort of matrix rows gives. A k-d tree
    (:func:`sine_jax.priors._geometry.knn`) proposes twice as many by the real distance, and the
    metric's (rounded) distance orders them, so the lists are the matrix path's unless a tie
    reaches past them. Returns ``(|q|, ≤ k)`` slots."""
    nodes = np.asarray(nodes, dtype=np.int64)

    def nearest(t: np.ndarray, q: np.ndarray, k: int) -> np.ndarray:
        kk = min(int(k), t.size - 1 if np.isin(q, t).any() else t.size)
        if kk <= 0:
            return np.zeros((q.size, 0), dtype=np.int64)
        slot_of = np.full(int(nodes.max()) + 1, -1, dtype=np.int64)
        slot_of[nodes[t]] = t
        near = knn(problem.instance, nodes[t], min(2 * kk, t.size), query=nodes[q])
        d = pair_rows(problem, nodes[q][:, None], near)
        sl = slot_of[near]
        order = np.lexsort((sl, d), axis=1)[:, :kk]
        return np.take_along_axis(sl, order, 1)

    return nearest


def nearest_neighbour_length(d, start: int = 0, size: int | None = None) -> float:
    """Length of the greedy nearest-neighbour cycle over a small dense matrix ``d``, or over
    ``size`` nodes whose distance rows ``d(i)`` are computed on demand."""
    row_of = d if callable(d) else d.__getitem__
    s = d.shape[0] if size is None else size
    if s <= 1:
        return 0.0
    seen = np.zeros(s, bool)
    cur, total = start, 0.0
    seen[cur] = True
    for _ in range(s - 1):
        _stop.check()
        r = row_of(cur)
        nxt = int(np.argmin(np.where(seen, np.inf, r)))
        total += float(r[nxt])
        seen[nxt] = True
        cur = nxt
    return total + float(row_of(cur)[start])


def nearest_neighbour_points(problem: Problem, nodes: np.ndarray) -> float:
    """:func:`nearest_neighbour_length` over ``nodes`` (from the first) without distance rows:
    a k-d tree over the nodes' coordinates proposes the nearest unvisited ones (rebuilt over
    the unvisited when half its points are visited) and the nearest unvisited one's distance,
    and the metric's distance picks among every unvisited node within one unit more (ties by
    position in ``nodes``, as the matrix path). For the coordinate metrics of :func:`point_kind`."""
    from scipy.spatial import cKDTree  # large layouts only

    nodes = np.asarray(nodes, dtype=np.int64)
    s = nodes.size
    if s <= 1:
        return 0.0
    pts = np.asarray(problem.instance.coords, dtype=np.float64)[nodes]
    p = {"manhattan": 1.0, "max": np.inf}.get(problem.instance.metric, 2.0)
    alive = np.ones(s, bool)
    alive[0] = False
    ids = np.flatnonzero(alive)
    tree = cKDTree(pts[ids])
    cur, total = 0, 0.0
    for left in range(s - 1, 0, -1):
        if left % 256 == 0:
            _stop.check()
        k = 8
        while True:
            kk = min(k, ids.size)
            dd, ii = tree.query(pts[cur], k=kk, p=p)
            got = ids[np.atleast_1d(ii)]
            live = alive[got]
            if live.any() or kk == ids.size:
                break
            k *= 4
        # every unvisited node within one unit of the nearest unvisited one's real distance:
        # all that a rounded metric (nint, ceil) may tie with it
        near = float(np.atleast_1d(dd)[live][0])
        ball = ids[np.asarray(tree.query_ball_point(pts[cur], r=near + 1.0, p=p), dtype=np.int64)]
        got = ball[alive[ball]]
        d = pair_rows(problem, np.full(got.size, nodes[cur]), nodes[got])
        j = int(got[np.lexsort((got, d))[0]])
        total += float(d[got == j][0])
        alive[j] = False
        cur = j
        if left > 1 and 2 * (left - 1) < ids.size:  # half the tree visited: rebuild it
            ids = np.flatnonzero(alive)
            tree = cKDTree(pts[ids])
    return total + float(pair_rows(problem, np.array([nodes[cur]]), np.array([nodes[0]]))[0])


def block_rows(problem: Problem, layout: Layout, k: int, rows: slice | None = None):
    """Robot ``k``'s block distances in time units (its legs over its speed), float64, by
    chunks of rows: ``(slice, (r, W))`` (:func:`~sine_jax.problem.problem.slot_distance_rows`)."""
    W = layout.width
    end_of = np.full(W, -1, dtype=np.int64)
    if layout.has_depot:
        end_of[W - 1] = k
    for r, D in slot_distance_rows(problem, layout.members[k], end_of, rows):
        yield r, D / problem.speed[k]
