"""HOST → DEVICE bridge: turn a Problem, a partition and the structural priors into the
colony's block layout and device arrays (:func:`prepare`).

Uses numpy for the arrays; the priors themselves are computed in :mod:`sine_jax.priors`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

import chex
import jax
import jax.numpy as jnp
import numpy as np

from . import _device, _stop, priors
from .colony.types import ColonyConfig, ProblemArrays
from .local_search.form import build_colony_ls
from .metric import PointDistances
from .objectives import device_limit
from .priors._geometry import knn
from .priors.partitions import balanced_sizes
from .problem.problem import Problem, slot_distance_rows

# ------------------------------------------------------------------------------ shape buckets
#: Sizes that set a compiled program's shapes are rounded up to buckets (:func:`bucket`):
#: multiples of ``BUCKET_STEP`` up to ``BUCKET_FINE``, then ``BUCKETS_PER_DOUBLING`` steps
#: between consecutive powers of two.
BUCKET_STEP = 8
BUCKET_FINE = 64
BUCKETS_PER_DOUBLING = 8


def bucket(n: int) -> int:
    """The shape bucket of a size ``n``: the smallest bucket ``≥ n``.

    Nearby problem sizes share compiled code because every size that sets a compiled
    program's shapes goes through here (the one place): the block width ``W`` (largest
    block's targets + the depot slot; joint allocation: all targets + the depot slot), and
    with it the flat LS arrays over ``m·W`` slots, the candidate lists and sine+'s ILS route
    width (the bounds' largest route + the depot copy). The extra slots are padding:
    ``valid`` false, never chosen by a construction, a move or a kick, zero distance and no
    pheromone read, so results stay feasible and equal under :func:`sine_jax.evaluate`.

    Buckets: ``n ≤ 64``: the next multiple of 8 (8, 16, …, 64); above: the next multiple of
    ``2^⌊log2(n−1)⌋ / 8``, i.e. 8 buckets per doubling (72, 80, …, 128, 144, …, 256, 288, …),
    so padding adds less than 12.5 % of ``n`` there. ``n ≤ 0`` stays as is.
    """
    n = int(n)
    if n <= 0:
        return n
    step = BUCKET_STEP
    if n > BUCKET_FINE:
        step = max(BUCKET_STEP, (1 << ((n - 1).bit_length() - 1)) // BUCKETS_PER_DOUBLING)
    return -(-n // step) * step


#: Candidate lists are switched on automatically when a robot block is wider than this
#: (measured: see benchmarks/RESULTS.md, "construction modes").
AUTO_CAND_WIDTH = 128
DEFAULT_CAND = 20


@dataclass(frozen=True)
class Layout:
    """Host-side map between local block slots and global nodes."""

    members: np.ndarray  # (m, W) int64 global node of each slot, -1 on padding
    size: np.ndarray  # (m,) targets per robot (joint: targets per block, i.e. all of them)
    width: int
    has_depot: bool
    joint: bool = False  # every block holds all targets (partition="joint")
    seed_sizes: np.ndarray | None = None  # joint: targets of each robot's seed tour
    bucketed: bool = False  # width rounded up by :func:`bucket` (padding slots added)

    def rounded(self, n: int) -> int:
        """``n`` rounded as this layout's sizes are: :func:`bucket` when bucketed, else ``n``."""
        return bucket(n) if self.bucketed else int(n)

    def to_routes(self, local_tours: np.ndarray) -> list[np.ndarray]:
        """``(m, W)`` local tours → ``m`` global target routes (depot slot dropped)."""
        out = []
        for k, t in enumerate(np.asarray(local_tours)):
            t = t[t >= 0]
            if self.has_depot:
                t = t[t != self.width - 1]
            out.append(self.members[k, t].astype(np.int64))
        return out

    def to_flat(self, routes, route_width: int) -> tuple[np.ndarray, np.ndarray]:
        """``m`` global target routes (any allocation) → the ILS's LS form: ``(m, L)`` int32
        flat slot ids (``k·W + s`` = slot ``s`` of block ``k``, every target at the one slot
        the partition gave it; with depots robot ``k``'s own depot slot first), ``-1``
        padding, and ``(m,)`` int32 entries per route (depot included)."""
        m, W = self.members.shape
        flat = self.members.reshape(-1)
        is_depot = np.zeros(flat.size, bool)
        if self.has_depot:
            is_depot[W - 1 :: W] = True
        where = {int(g): i for i, g in enumerate(flat) if g >= 0 and not is_depot[i]}
        out = np.full((m, route_width), -1, dtype=np.int32)
        cnt = np.zeros(m, dtype=np.int32)
        for k, r in enumerate(routes):
            seq = ([k * W + W - 1] if self.has_depot else []) + [where[int(g)] for g in r]
            if len(seq) > route_width:
                raise ValueError(f"routes[{k}]: {len(seq)} entries, more than the route width {route_width}")
            out[k, : len(seq)] = seq
            cnt[k] = len(seq)
        return out, cnt

    def to_local(self, routes) -> np.ndarray:
        """``m`` global target routes (consistent with the partition) → ``(m, W)`` local tours."""
        m, W = self.members.shape
        out = np.full((m, W), -1, dtype=np.int32)
        for k, r in enumerate(routes):
            slot = {int(g): s for s, g in enumerate(self.members[k]) if g >= 0}
            seq = ([W - 1] if self.has_depot else []) + [slot[int(g)] for g in r]
            out[k, : len(seq)] = seq
        return out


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
        d = _pair_rows(problem, np.full(got.size, nodes[cur]), nodes[got])
        j = int(got[np.lexsort((got, d))[0]])
        total += float(d[got == j][0])
        alive[j] = False
        cur = j
        if left > 1 and 2 * (left - 1) < ids.size:  # half the tree visited: rebuild it
            ids = np.flatnonzero(alive)
            tree = cKDTree(pts[ids])
    return total + float(_pair_rows(problem, np.array([nodes[cur]]), np.array([nodes[0]]))[0])


def _block_rows(problem: Problem, layout: Layout, k: int, rows: slice | None = None):
    """Robot ``k``'s block distances in time units (its legs over its speed), float64, by
    chunks of rows: ``(slice, (r, W))`` (:func:`~sine_jax.problem.problem.slot_distance_rows`)."""
    W = layout.width
    end_of = np.full(W, -1, dtype=np.int64)
    if layout.has_depot:
        end_of[W - 1] = k
    for r, D in slot_distance_rows(problem, layout.members[k], end_of, rows):
        yield r, D / problem.speed[k]


def _in_order(problem: Problem, nodes: np.ndarray, order: np.ndarray | None) -> np.ndarray:
    """``nodes`` sorted by their position in ``order`` (a permutation of all nodes; None = ids)."""
    if order is None:
        return np.sort(nodes)
    rank = np.empty(problem.n, dtype=np.int64)
    rank[np.asarray(order)] = np.arange(problem.n)
    return nodes[np.argsort(rank[nodes], kind="stable")]


#: The seed-tour orders :func:`prepare` offers (``seed_tours``).
SEED_TOURS = ("restricted", "blocks", "auto")


def block_order(problem: Problem, labels: np.ndarray) -> np.ndarray:
    """A permutation of all nodes in which every block's targets follow a Christofides tour of
    that block alone (:func:`sine_jax.priors.christofides` over its targets and, with depots,
    its robot's depot, read from the depot on), so its seed tour has none of the jumps that a
    tour of all nodes restricted to the block makes where it crosses other blocks. The
    matching is the automatic one (exact up to ``AUTO_EXACT_MAX_ODD`` odd vertices); each
    block's tour is cached on disk like the global one."""
    dep = problem.robot_depots
    parts = []
    for k in range(problem.n_robots):
        own = np.flatnonzero(labels == k)
        nodes = own if dep is None else np.union1d(own, [int(dep[k])])
        if nodes.size <= 3:  # every order of three nodes is the same cycle
            parts.append(own)
            continue
        tour = priors.christofides(problem, nodes=nodes).tour
        if dep is not None:
            tour = np.roll(tour, -int(np.flatnonzero(tour == int(dep[k]))[0]))
        parts.append(tour[np.isin(tour, own)])
    seen = np.concatenate(parts) if parts else np.zeros(0, np.int64)
    rest = np.setdiff1d(np.arange(problem.n), seen)  # depots (and anything unlabelled)
    return np.concatenate([seen, rest]).astype(np.int64)


def block_width(targets: int, has_depot: bool, bucketed: bool = True) -> int:
    """``W`` of a block holding up to ``targets`` targets (+ the depot slot), rounded up by
    :func:`bucket` when ``bucketed``."""
    w = int(targets) + int(has_depot)
    return bucket(w) if bucketed else w


def build_joint_layout(problem: Problem, order: np.ndarray | None = None, bucketed: bool = True) -> Layout:
    """Joint allocation: every robot's block holds all targets (in ``order``), plus its depot.

    The seed solution cuts ``order`` into ``m`` consecutive pieces of
    :func:`~sine_jax.priors.partitions.balanced_sizes` (robot ``k`` takes piece ``k``).
    Targets fill slots ``0 … n_t−1`` of every block; with ``bucketed`` the width is
    :func:`bucket` ed and the slots between the targets and the depot slot are padding.
    """
    m = problem.n_robots
    g = _in_order(problem, problem.targets, order)
    S = len(g)
    has_depot = problem.mode != "free"
    W = block_width(S, has_depot, bucketed)
    members = np.full((m, W), -1, dtype=np.int64)
    members[:, :S] = g
    if has_depot:
        members[:, W - 1] = problem.robot_depots
    return Layout(
        members,
        np.full(m, S),
        W,
        has_depot,
        joint=True,
        seed_sizes=balanced_sizes(problem),
        bucketed=bucketed,
    )


def build_layout(
    problem: Problem, labels: np.ndarray, order: np.ndarray | None = None, bucketed: bool = True
) -> Layout:
    """Slots per robot from partition ``labels`` (``(n,)``, -1 on depots).

    Members of each subset are listed in the order of ``order`` (e.g. the Christofides tour),
    so the seed tour of every block is simply ``0, 1, …, s−1``. Blocks smaller than the
    largest are padded to the common width ``W``; with ``bucketed`` ``W`` is rounded up by
    :func:`bucket` (every block then may have padding slots).
    """
    m = problem.n_robots
    labels = np.asarray(labels)
    groups = [_in_order(problem, np.flatnonzero(labels == k), order) for k in range(m)]
    S = max(len(g) for g in groups)
    has_depot = problem.mode != "free"
    W = block_width(S, has_depot, bucketed)
    members = np.full((m, W), -1, dtype=np.int64)
    for k, g in enumerate(groups):
        members[k, : len(g)] = g
        if has_depot:
            members[k, W - 1] = problem.robot_depots[k]
    return Layout(
        members=members,
        size=np.array([len(g) for g in groups]),
        width=W,
        has_depot=has_depot,
        bucketed=bucketed,
    )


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
    into the legs by :func:`~sine_jax.problem.problem.slot_distances`; #36's one edit here)."""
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


def _pair_rows(problem: Problem, a: np.ndarray, b: np.ndarray) -> np.ndarray:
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
        d = _pair_rows(problem, nodes[q][:, None], near)
        sl = slot_of[near]
        order = np.lexsort((sl, d), axis=1)[:, :kk]
        return np.take_along_axis(sl, order, 1)

    return nearest


def _point_block(problem: Problem, layout: Layout, k: int, K: int, n_cand: int, succ: np.ndarray):
    """Robot ``k``'s candidate lists ``(W, K)`` (slots; nearest target slots first:
    :func:`nearest_slots`), their first ``n_cand`` legs, the seed legs ``(W,)`` and the least
    positive candidate leg, in time units — without a ``W × W`` matrix."""
    W = layout.width
    mem = layout.members[k]
    s = int(layout.size[k])
    cand = np.tile(np.arange(W)[:, None], (1, K)).astype(np.int32)
    rows = np.flatnonzero(mem >= 0)
    if s > 1:
        near = nearest_slots(problem, mem)(np.arange(s), rows, K)
        cand[rows, : near.shape[1]] = near
    spd = float(problem.speed[k])
    d_cand = _pair_rows(problem, mem[:, None], mem[cand[:, :n_cand]]) / spd
    d_cand[mem < 0] = 0.0
    has = succ >= 0
    leg = np.zeros(W)
    leg[has] = _pair_rows(problem, mem[has], mem[succ[has]]) / spd
    pos = d_cand[d_cand > 0]
    return cand, d_cand, leg, float(pos.min()) if pos.size else np.inf


#: Length of the distance-sorted list in which a construction step whose ``n_cand`` candidates are
#: all visited looks for the nearest unvisited slot before a dense pass.
FALLBACK_CAND = 64


def build_arrays(
    problem: Problem,
    layout: Layout,
    mst_edges: np.ndarray,
    n_cand: int,
    sparse: bool = False,
    points: bool = False,
) -> ProblemArrays:
    """Device arrays for the partitioned colony.

    Args:
      problem: the problem.
      layout: slots (see :func:`build_layout`).
      mst_edges: ``(n−1, 2)`` global backbone edges ``T*``.
      n_cand: candidate-list length (0 = dense).
      sparse: log η and the backbone only on the first ``n_cand`` candidates of each slot,
        ``(m, W, n_cand)`` (:class:`~sine_jax.colony.types.ColonyConfig`'s ``sparse``; needs
        ``n_cand > 0``). The distances are then built in float32 chunk by chunk of rows,
        without a float64 ``W × W`` matrix (the same values after the cast).
      points: (sparse only) no distance matrix at all: the device computes the distances from
        the slots' coordinates (:func:`point_distances`), and the candidate lists come from a
        k-d tree (:func:`_point_block`; ties in the tree's order).
    """
    if points and not sparse:
        raise ValueError("points: distances from coordinates need the sparse layout")
    if sparse and n_cand <= 0:
        raise ValueError(f"sparse: the sparse layout needs candidate lists, got n_cand={n_cand}")
    m, W = layout.members.shape
    valid = layout.members >= 0
    # Seed tours: the (Christofides-ordered) members in slot order (needs no distance).
    seed = np.full((m, W), -1, dtype=np.int32)
    seqs = []
    offsets = np.concatenate([[0], np.cumsum(layout.seed_sizes)]) if layout.joint else None
    for k in range(m):
        own = range(offsets[k], offsets[k + 1]) if layout.joint else range(layout.size[k])
        seq = np.array(([W - 1] if layout.has_depot else []) + list(own), dtype=np.int64)
        seed[k, : len(seq)] = seq
        seqs.append(seq)

    # Robot k's block in time units: its legs (the depot slot's column is its end:
    # slot_distances) over its speed, row chunk by row chunk. Candidate lists inside each
    # block, nearest first (real target slots only; padded with the row's own slot, which is
    # always visited): construction samples among the first ``n_cand`` and falls back to the
    # first unvisited of the whole (longer) list.
    K = max(1, min(max(n_cand, FALLBACK_CAND), W - 1)) if n_cand > 0 else 1
    n_cand = min(n_cand, K)  # a block narrower than the lists: every other slot
    cand = np.tile(np.arange(W)[None, :, None], (m, 1, K)).astype(np.int32)
    dist = None if points else np.zeros((m, W, W), dtype=np.float32 if sparse else np.float64)
    d_cand = np.zeros((m, W, n_cand)) if sparse else None  # float64 legs of the candidate entries
    seed_len = np.zeros(m)
    low = np.inf
    for k in range(m):
        s = int(layout.size[k])
        seq = seqs[k]
        succ = np.full(W, -1, dtype=np.int64)
        succ[seq] = np.roll(seq, -1)
        if points:
            cand[k], d_cand[k], leg, lo_k = _point_block(problem, layout, k, K, n_cand, succ)
            low = min(low, lo_k)
        else:
            leg = np.zeros(W)
            for r, D in _block_rows(problem, layout, k):
                _stop.check()
                dist[k, r] = D
                low = min(low, float(np.min(D, where=D > 0, initial=np.inf)))
                i = np.arange(r.start, r.stop)
                has = succ[i] >= 0
                leg[i[has]] = D[has.nonzero()[0], succ[i[has]]]
                if n_cand > 0 and s > 1:
                    dk = D[:, :s].copy()
                    mine = i < s
                    dk[mine.nonzero()[0], i[mine]] = np.inf
                    kk = min(K, s - 1)
                    nn = np.argsort(dk, axis=1, kind="stable")[:, :kk]
                    del dk
                    ok = valid[k, i]
                    cand[k, i[ok], :kk] = nn[ok]
                if sparse:
                    d_cand[k, r] = np.take_along_axis(D, cand[k, r, :n_cand], axis=1)
        seed_len[k] = leg[seq].sum() if len(seq) > 1 else 0.0
    tiny = (low if np.isfinite(low) else 1.0) * 1e-3

    # η = 1/d, duplicate points (d = 0) get a tiny positive d so η stays finite; the backbone
    # restricted to blocks: B_k = T* ∩ (V_k × V_k), depot edges of robot k included. Dense: on
    # every entry; sparse: on the candidate entries (k, s, j) = edge (s, cand[k, s, j]).
    if sparse:
        cols = cand[..., :n_cand]
        d = d_cand
        both = valid[:, :, None] & np.take_along_axis(valid[:, None, :], cols.reshape(m, 1, -1), 2).reshape(
            cols.shape
        )
    else:
        d = dist
        both = valid[:, :, None] & valid[:, None, :]
    log_eta = np.where(both, -np.log(np.where(d > 0, d, tiny)), 0.0).astype(np.float32)
    del d, d_cand, both
    backbone = np.zeros(log_eta.shape, dtype=np.float32)
    edges = np.asarray(mst_edges, dtype=np.int64).reshape(-1, 2)
    if sparse and edges.size:  # entry (k, s, j) is on B_k iff (members[k, s], members[k, cand]) ∈ T*
        n_all = int(max(layout.members.max(), edges.max())) + 1
        keys = np.concatenate([edges[:, 0] * n_all + edges[:, 1], edges[:, 1] * n_all + edges[:, 0]])
        for k in range(m):
            a = layout.members[k][:, None]
            b = layout.members[k][cols[k]]
            backbone[k] = (a >= 0) & (b >= 0) & np.isin(a * n_all + b, keys)
    elif edges.size:
        slot_of: dict[int, list[tuple[int, int]]] = {}
        for k in range(m):
            for s in np.flatnonzero(valid[k]):
                slot_of.setdefault(int(layout.members[k, s]), []).append((k, int(s)))
        for a, b in edges:
            for ka, sa in slot_of.get(int(a), []):
                for kb, sb in slot_of.get(int(b), []):
                    if ka == kb:
                        backbone[ka, sa, sb] = backbone[ka, sb, sa] = 1.0

    # NN reference lengths (τ0 scale, C^nn): on the float64 matrix (dense) or row by row.
    nn_len = np.zeros(m)
    for k in range(m):
        sub = seqs[k]
        if points:
            nn_len[k] = nearest_neighbour_points(problem, layout.members[k][sub]) / problem.speed[k]
        elif sparse:

            def row(c, k=k, sub=sub):
                return next(_block_rows(problem, layout, k, slice(int(sub[c]), int(sub[c]) + 1)))[1][0, sub]

            nn_len[k] = nearest_neighbour_length(row, size=len(sub))
        else:
            nn_len[k] = nearest_neighbour_length(dist[k][np.ix_(sub, sub)])
    return ProblemArrays(
        dist=point_distances(problem, layout.members, 1.0 / problem.speed)
        if points
        else _device.put(dist, np.float32),
        log_eta=_device.put(log_eta),
        backbone=_device.put(backbone),
        valid=_device.put(valid),
        size=_device.put(layout.size, np.int32),
        cand=_device.put(cand),
        seed_tours=_device.put(seed),
        seed_lengths=_device.put(seed_len, np.float32),
        nn_lengths=_device.put(np.maximum(nn_len, tiny), np.float32),
        lo=_device.put(problem.bounds[0], np.int32),
        hi=_device.put(problem.bounds[1], np.int32),
        limit=None if problem.max_length is None else _device.put(device_limit(problem), np.float32),
    )


# ------------------------------------------------------------------------------ preparation
@dataclass(frozen=True)
class Prepared:
    """A problem made ready for the device: layout, arrays, static config."""

    problem: Problem
    layout: Layout
    arrays: ProblemArrays
    cfg: ColonyConfig
    priors: dict


#: Bytes per entry of the ``m × W × W`` block arrays: the host's float64 build (distances and
#: their temporaries, log η) and the float32 device copies (distances, log η, backbone, τ, the
#: logits of an iteration). Checked on rl5915 with one robot (35 M entries): peak RSS of
#: ``prepare`` 2.47 GB against the estimate's 2.38 GB plus JAX's ~0.3 GB baseline.
HOST_BYTES_PER_ENTRY = 48
DEVICE_BYTES_PER_ENTRY = 20
#: The same in the sparse layout, per ``W × W`` entry: the float32 distances, on the host and
#: on the device (none with distances from coordinates, :func:`use_points`); and per
#: candidate entry (host and device alike): log η, backbone, τ and the logits in float32 plus
#: their float64 build.
SPARSE_HOST_BYTES_PER_ENTRY = 4
SPARSE_DEVICE_BYTES_PER_ENTRY = 4
SPARSE_BYTES_PER_CAND = 40
#: The sparse build's temporaries: a few float64 chunks of ``PAIR_CHUNK`` entries.
SPARSE_CHUNK_BYTES = 4 * 8 * 4_000_000
#: Host bytes per node pair of the priors' dense MST (the distance matrix and scipy's copies):
#: measured 436 MB at 3000 nodes.
PRIOR_BYTES_PER_PAIR = 48
#: Device bytes per (ant, robot, slot) of one iteration: tours, visited masks, the step's
#: logits and noise rows, the lengths' gathers (plus, transiently, up to 64 MB of noise drawn
#: in bulk: :data:`sine_jax.colony.construct.BULK_NOISE_MAX`).
DEVICE_BYTES_PER_ANT_SLOT = 16
#: Bytes per entry of the local search's ``N × N`` distances (sine+'s ILS, ``local_search=``):
#: the host's float64 build and the float32 device copy (the candidate search goes by row
#: chunks of :data:`~sine_jax.problem.problem.PAIR_CHUNK` entries, a constant on top).
HOST_BYTES_PER_LS_ENTRY = 8
DEVICE_BYTES_PER_LS_ENTRY = 4


def memory_estimate(
    m: int,
    width: int,
    n_ants: int = 0,
    ls_nodes: int = 0,
    n_cand: int = 0,
    n_nodes: int = 0,
    points: bool = False,
    ls_points: bool = False,
) -> dict[str, int]:
    """Bytes the block layout of ``m`` blocks of width ``W`` needs, with ``n_ants`` ants per
    iteration and a local search over ``ls_nodes`` LS nodes: ``{"host", "device", "priors"}``.
    ``n_cand > 0``: the sparse layout (the distances alone stay ``W × W``, built in float32 by
    row chunks; τ, log η, the backbone and the logits are ``W × n_cand`` per block).
    ``n_nodes``: the instance's size, for the host priors' transient peak before the blocks
    are built (the dense MST up to :data:`~sine_jax.priors.DENSE_MST_MAX` nodes). On a CPU
    backend the device arrays live in host memory too: the peak is then about
    ``max(priors, host + device)`` (:func:`peak_bytes`). ``tests/test_memory.py`` checks it
    against the measured peak of a preparation. ``points`` / ``ls_points``: the colony's / the
    local search's distances are computed from coordinates (:func:`use_points`), so their
    ``W × W`` / ``N × N`` entries cost nothing (the coordinates are in the per-slot terms)."""
    entries = 0 if points else int(m) * int(width) ** 2
    ants = int(n_ants) * int(m) * int(width) * DEVICE_BYTES_PER_ANT_SLOT
    ls = 0 if ls_points else int(ls_nodes) ** 2
    if n_cand > 0:
        few = int(m) * int(width) * int(n_cand)
        host = entries * SPARSE_HOST_BYTES_PER_ENTRY + few * SPARSE_BYTES_PER_CAND + SPARSE_CHUNK_BYTES
        device = entries * SPARSE_DEVICE_BYTES_PER_ENTRY + few * SPARSE_BYTES_PER_CAND
    else:
        host, device = entries * HOST_BYTES_PER_ENTRY, entries * DEVICE_BYTES_PER_ENTRY
    dense_mst = 0 < int(n_nodes) <= priors.DENSE_MST_MAX
    return {
        "host": host + ls * HOST_BYTES_PER_LS_ENTRY,
        "device": device + ants + ls * DEVICE_BYTES_PER_LS_ENTRY,
        "priors": int(n_nodes) ** 2 * PRIOR_BYTES_PER_PAIR if dense_mst else 0,
    }


def peak_bytes(est: dict[str, int], device_separate: bool = False) -> dict[str, int]:
    """The peaks an estimate (:func:`memory_estimate`) implies: ``{"host", "device"}``; with
    the device's memory apart from the host's (an accelerator) or not (a CPU backend)."""
    if device_separate:
        return {"host": max(est["priors"], est["host"]), "device": est["device"]}
    return {"host": max(est["priors"], est["host"] + est["device"]), "device": 0}


def available_memory() -> dict[str, int | None]:
    """Bytes available now: ``{"host": MemAvailable (Linux; else physical memory), "device": the
    accelerator's limit, or None on a CPU backend}``."""
    host = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    host = int(line.split()[1]) * 1024
                    break
    except OSError:
        pass
    if host is None:
        try:
            host = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            host = None
    device = None
    try:
        dev = jax.devices()[0]
        if dev.platform != "cpu":
            device = (dev.memory_stats() or {}).get("bytes_limit")
    except Exception:
        device = None
    return {"host": host, "device": device}


def check_memory(
    problem: Problem,
    width: int,
    n_ants: int = 0,
    ls_nodes: int = 0,
    n_cand: int = 0,
    points: bool = False,
    ls_points: bool = False,
) -> None:
    """Refuse up front (``ValueError`` naming the size, the estimate and the way out) a layout
    whose estimate does not fit the memory available now (``n_cand > 0``: the sparse one;
    ``points`` / ``ls_points``: distances from coordinates, :func:`memory_estimate`)."""
    m = problem.n_robots
    est = memory_estimate(m, width, n_ants, ls_nodes, n_cand, problem.n, points, ls_points)
    avail = available_memory()
    need = peak_bytes(est, device_separate=avail["device"] is not None)
    host_need = need["host"]
    gib = 2.0**30
    problems = []
    if avail["host"] is not None and host_need > avail["host"]:
        problems.append(f"{host_need / gib:.1f} GiB of host memory, {avail['host'] / gib:.1f} GiB available")
    if avail["device"] is not None and est["device"] > avail["device"]:
        problems.append(f"{est['device'] / gib:.1f} GiB on the device, {avail['device'] / gib:.1f} GiB there")
    if problems:
        raise ValueError(
            f"problem: {problem.instance.name} with {m} robot(s) and {n_ants} ants needs {m} "
            f"{'sparse ' if n_cand else 'dense '}block(s) of {width} × {width} slots"
            + (f" and a local search over {ls_nodes} nodes" if ls_nodes else "")
            + f": about {' and '.join(problems)} (estimate); use more robots (blocks of about "
            f"⌈n/m⌉ targets), fewer ants or a smaller instance"
        )


def check_int(name: str, v, lo: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise ValueError(f"{name}: must be an integer >= {lo}, got {v!r}")
    return int(v)


def prepare(
    problem: Problem,
    n_ants: int = 50,
    partition: str | np.ndarray = "angle",
    candidates: int | str = "auto",
    seed: int = 0,
    chunk: int = 50,
    greedy: bool = False,
    bucketed: bool = True,
    sparse: bool | str = "auto",
    points: bool | str = "auto",
    seed_tours: str = "restricted",
) -> Prepared:
    """Compute the host priors and build the device arrays.

    Args:
      problem: the problem.
      n_ants: ants per iteration.
      partition: ``"angle"``, ``"kmeans"``, ``"mst"`` (see :func:`sine_jax.priors.partition`),
        an explicit ``(n,)`` label array (``-1`` on depots), or ``"joint"``: no fixed split,
        the ants allocate targets while they build (:mod:`sine_jax.colony.construct_joint`).
      candidates: candidate-list length ``K`` (0 = dense), or ``"auto"``: ``K = 20`` when a
        robot block is wider than :data:`AUTO_CAND_WIDTH`.
      seed: partition seed (k-means initialisation).
      chunk: iterations per compiled scan chunk.
      greedy: compile in the greedy choice (``Params.q0``).
      bucketed: round the block width up by :func:`bucket` (padding slots), so that nearby
        problem sizes reuse the compiled programs; ``False``: the exact width.
      sparse: hold τ, log η and the backbone only on the candidate edges, ``(m, W, K)``
        instead of ``(m, W, W)`` (:class:`~sine_jax.colony.types.ColonyConfig`'s ``sparse``):
        ``"auto"`` (default) wherever candidate lists are on and the partition is fixed
        (joint allocation reads the dense arrays); ``True`` requires that; ``False``: dense.
        The solver passes ``False`` for the algorithms whose rules need the dense τ
        (:func:`sine_jax.colony.engine.supports_sparse`).
      points: compute the distances on device from the coordinates instead of holding the
        ``m × W × W`` matrix (:func:`use_points`; sparse layout only): ``"auto"`` (default)
        above :data:`POINT_MIN_ENTRIES` entries where the metric allows it; ``True`` requires
        it; ``False``: the matrix.
      seed_tours: the order of each block's members, which is its seed tour:
        ``"restricted"`` (default, SINE's ``T*|V_k``): the Christofides tour of all nodes
        restricted to the block; ``"blocks"``: a Christofides tour of the block's own targets
        (and its depot), :func:`block_order` (fixed partitions only; on the paper's rl1304
        with 2 robots it starts the search 6 % shorter); ``"auto"``: ``"blocks"`` where some
        block holds more than :data:`AUTO_CAND_WIDTH` targets, else ``"restricted"`` (small
        blocks: the restricted tour has few jumps, and on mTSPLib's rat99 with 5 robots at
        40 s it measured better).
    """
    if seed_tours not in SEED_TOURS:
        raise ValueError(f"seed_tours: must be one of {', '.join(SEED_TOURS)}, got {seed_tours!r}")
    n_ants = check_int("n_ants", n_ants)
    use_points(problem, 0, points)  # validates the option before any prior
    chunk = check_int("chunk", chunk)
    joint = isinstance(partition, str) and partition == "joint"
    dep = int(problem.mode != "free")
    # Before any prior: the narrowest layout possible (joint: every block holds all targets).
    fewest = problem.n_targets if joint else -(-problem.n_targets // problem.n_robots)
    narrowest = block_width(fewest, bool(dep), bucketed)
    if sparse not in ("auto", True, False):
        raise ValueError(f"sparse: must be 'auto', True or False, got {sparse!r}")

    def layout_cand(width: int) -> tuple[int, bool]:  # (n_cand, sparse) of a layout this wide
        if candidates == "auto":
            k = DEFAULT_CAND if width > AUTO_CAND_WIDTH else 0
        else:
            k = check_int("candidates", candidates, lo=0)
        return k, (bool(k > 0 and not joint) if sparse == "auto" else bool(sparse))

    if sparse is True and (joint or candidates == 0):
        raise ValueError(
            "sparse: the sparse layout needs candidate lists (candidates > 0) and a fixed "
            f"partition, got candidates={candidates!r}, partition={partition!r}"
        )

    def layout_points(width: int, sparse_w: bool) -> bool:
        return sparse_w and use_points(problem, problem.n_robots * width**2, points)

    k0, sparse0 = layout_cand(narrowest)
    check_memory(problem, narrowest, n_ants, n_cand=k0 * sparse0, points=layout_points(narrowest, sparse0))
    mst = priors.mst(problem)
    ch = priors.christofides(problem)
    if joint:
        if problem.mode == "free" and problem.n_targets < problem.n_robots:
            raise ValueError(
                f"partition: 'joint' with free cycles needs at least one target per robot, "
                f"got {problem.n_targets} targets for {problem.n_robots} robots"
            )
        labels = None
        layout = build_joint_layout(problem, order=ch.tour, bucketed=bucketed)
    else:
        if isinstance(partition, str):
            labels = priors.partition(problem, method=partition, seed=seed)
        else:
            labels = np.asarray(partition)
            if labels.shape != (problem.n,):
                raise ValueError(f"partition: expected {problem.n} labels, got shape {labels.shape}")
        _check_labels(problem, labels)
        big = np.bincount(labels[labels >= 0], minlength=problem.n_robots).max() > AUTO_CAND_WIDTH
        # one robot: its block is every target, whose tour is the global one already
        own = problem.n_robots > 1 and (seed_tours == "blocks" or (seed_tours == "auto" and big))
        order = block_order(problem, labels) if own else ch.tour
        layout = build_layout(problem, labels, order=order, bucketed=bucketed)
    n_cand, sparse = layout_cand(layout.width)
    if sparse and n_cand == 0:  # sparse=True with automatic candidates on a narrow layout
        raise ValueError(
            f"sparse: the sparse layout needs candidate lists, and candidates='auto' turns them "
            f"on only for blocks wider than {AUTO_CAND_WIDTH} slots (this one: {layout.width})"
        )
    on_points = layout_points(layout.width, sparse)
    if points is True and not on_points:
        raise ValueError("points: distances from coordinates need the sparse layout (sparse=True)")
    check_memory(problem, layout.width, n_ants, n_cand=n_cand if sparse else 0, points=on_points)
    arrays = build_arrays(problem, layout, mst.edges, n_cand, sparse=sparse, points=on_points)
    cfg = ColonyConfig(
        n_ants=n_ants,
        n_robots=problem.n_robots,
        width=layout.width,
        has_depot=layout.has_depot,
        n_cand=min(n_cand, int(arrays.cand.shape[-1])) if n_cand > 0 else 0,
        chunk=chunk,
        greedy=greedy,
        joint=joint,
        sparse=sparse,
    )
    _check_arrays(arrays, problem.n_robots, layout.width, cfg.n_cand if sparse else layout.width)
    return Prepared(problem, layout, arrays, cfg, {"mst": mst, "christofides": ch, "labels": labels})


def _check_arrays(arrays: ProblemArrays, m: int, W: int, K: int) -> None:
    """Shapes and dtypes the device code relies on (chex asserts; a mismatch is a bug here);
    ``K`` the entries per slot of log η and the backbone (``W`` dense)."""
    if isinstance(arrays.dist, PointDistances):
        chex.assert_shape(arrays.dist.xy, (m, W, 2))
    else:
        chex.assert_shape(arrays.dist, (m, W, W))
        chex.assert_type(arrays.dist, jnp.float32)
    chex.assert_shape([arrays.log_eta, arrays.backbone], (m, W, K))
    chex.assert_shape([arrays.valid, arrays.seed_tours], (m, W))
    chex.assert_shape([arrays.size, arrays.seed_lengths, arrays.nn_lengths, arrays.lo, arrays.hi], (m,))
    chex.assert_type([arrays.log_eta, arrays.seed_lengths], jnp.float32)
    chex.assert_type([arrays.seed_tours, arrays.size, arrays.cand], jnp.int32)


#: ``local_search=True``: the iteration's 2 best solutions (and the best-so-far), ≤ 100 moves each.
LS_DEFAULTS = {"ants": 2, "moves": 100}


def ls_options(local_search) -> dict | None:
    """Parse ``local_search=``: ``None`` / ``False`` (off), ``True`` (:data:`LS_DEFAULTS`), an
    int (that many iteration-best solutions), or a dict with ``ants``, ``moves`` and ``inter``
    (moves between robots; default: on with joint allocation, which it needs)."""
    if local_search is None or local_search is False:
        return None
    if local_search is True:
        return dict(LS_DEFAULTS)
    if isinstance(local_search, (int, np.integer)):
        return {**LS_DEFAULTS, "ants": check_int("local_search", local_search)}
    if isinstance(local_search, dict):
        unknown = set(local_search) - {"ants", "moves", "inter"}
        if unknown:
            raise ValueError(f"local_search: unknown key(s) {sorted(unknown)}; known: ants, moves, inter")
        out = dict(LS_DEFAULTS)
        for k in ("ants", "moves"):
            if k in local_search:
                out[k] = check_int(f"local_search.{k}", local_search[k])
        if "inter" in local_search:
            if not isinstance(local_search["inter"], (bool, np.bool_)):
                raise ValueError(f"local_search.inter: must be a bool, got {local_search['inter']!r}")
            out["inter"] = bool(local_search["inter"])
        return out
    raise ValueError(
        f"local_search: expected None, a bool, an int (solutions per iteration) or a dict "
        f"with ants / moves / inter, got {local_search!r}"
    )


def with_local_search(prep: Prepared, opts: dict | None) -> Prepared:
    """``prep`` with the local-search switches in its config and, when on, the LS arrays
    (:func:`sine_jax.local_search.form.build_colony_ls`) in its device arrays."""
    if opts is None:
        if prep.cfg.ls_ants == 0:
            return prep
        return replace(prep, cfg=replace(prep.cfg, ls_ants=0))
    inter = opts.get("inter", prep.cfg.joint)
    if inter and not prep.cfg.joint:
        raise ValueError(
            "local_search.inter: moves between robots need partition='joint' (a fixed "
            "partition keeps each robot's targets)"
        )
    arrays = prep.arrays
    if arrays.ls is None:
        ls, ids, slot = build_colony_ls(prep.problem, prep.layout)
        arrays = arrays._replace(ls=ls, ls_ids=_device.put(ids), ls_slot=_device.put(slot))
    cfg = replace(prep.cfg, ls_ants=opts["ants"], ls_moves=opts["moves"], ls_inter=inter)
    return replace(prep, arrays=arrays, cfg=cfg)


def _check_labels(problem: Problem, labels: np.ndarray) -> None:
    m = problem.n_robots
    t = problem.targets
    lab = labels[t]
    if np.any((lab < 0) | (lab >= m)):
        bad = int(t[np.argmax((lab < 0) | (lab >= m))])
        raise ValueError(f"partition: target {bad} has label {labels[bad]}, expected 0..{m - 1}")
    counts = np.bincount(lab, minlength=m)
    lo, hi = problem.bounds
    for k in range(m):
        if not lo[k] <= counts[k] <= hi[k]:
            raise ValueError(
                f"partition: robot {k} gets {counts[k]} targets, outside the bounds [{lo[k]}, {hi[k]}]"
            )
