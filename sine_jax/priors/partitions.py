"""Partitions of the targets among the robots (paper §3.4: "by angle or clustering").

Every method returns ``labels`` ``(n,)`` int64: robot ``k``'s targets carry ``k``, depots ``-1``.
Robot ``k`` gets exactly ``sizes[k]`` targets; by default :func:`balanced_sizes` — ``⌊n_t/m⌋``
or ``⌈n_t/m⌉`` when those fit the problem's per-robot bounds, else the most even sizes inside
the bounds. All methods are deterministic for a given ``seed``.

* ``angle``: sectors around the targets' centroid (around the depot for a shared depot). Targets
  are sorted by angle (ties by radius, then id) and cut into consecutive blocks of the wanted
  sizes; of the ``n_t`` rotations the one whose widest sector is narrowest is chosen (then the
  largest total angular gap at the cuts, then the first), so cuts fall into empty directions.
* ``kmeans``: capacity-balanced k-means: k-means++ seeding (``seed``), then up to
  :data:`KMEANS_ROUNDS` Lloyd rounds (stopping early when the labels repeat) whose assignment
  step is an exact transportation problem — each target to one cluster, cluster ``k`` receiving
  ``sizes[k]`` targets, minimum total squared distance — solved by :func:`balanced_assignment`:
  column prices from a few dual-ascent rounds, a regret-greedy start (targets with the largest gap
  between their best and second-best cluster choose first), then cancelling negative cycles of
  the ``m``-cluster exchange graph, optimal once none is left (the tests cross-check it against
  ``linear_sum_assignment`` on cluster slots, which is much slower beyond ~2000 targets).
  Instances with explicit weights and no display coordinates are embedded by classical MDS (top
  two eigenvectors of the double-centred squared distances); ``geo`` / ``haversine`` use an
  equirectangular projection.
* ``mst``: an MST over the targets, cut ``m - 1`` times; each cut removes the tree edge whose
  detached side is closest to the next wanted size (earlier cuts' errors spread over the parts
  still to cut), so every part starts as a connected subtree. Exact sizes, which connected
  pieces often cannot reach, are then restored in three steps, each repeated while it applies:
  (1) move a whole branch of an over-full part, hanging by one edge and touching an adjacent
  under-full part, into that part (both stay connected); (2) move single leaf nodes along a path
  of adjacent parts towards an under-full one (each hop moves a leaf of its part's subtree that
  touches the next part; connectivity kept); (3) otherwise move the leaf of an over-full part
  nearest to an under-full part into it directly: the giving part stays connected, the receiving
  part may get an island next to it. ``partition(..., info=True)[1]["disconnected_moves"]`` counts step 3
  (e.g. 0–10 on the paper's instances with 2–4 robots, a few dozen at 8 robots).
* ``split``: route first, cluster second — the Christofides tour over all nodes is cut into ``m``
  consecutive stretches by dynamic programming so that the *sum* of the resulting routes (each
  stretch closed through the shared depot, or on itself for free cycles, over every rotation of
  the tour) is smallest, with robot ``k``'s count anywhere in its ``[min_targets, max_targets]``
  (or exactly ``sizes[k]`` when given). It is the one method whose sizes follow the objective
  rather than :func:`balanced_sizes`: for min-sum with loose bounds the optimum gives most robots
  the minimum and a few the maximum. Shared depot or free cycles only. ``split-max``: the same
  cut minimising the *longest* route instead (min-max).

Per-robot depots: the parts are built as above and then matched to robots by
``linear_sum_assignment`` on the mean distance from each robot's depot to each part (among parts
of the robot's size), so robot ``k``'s targets lie near its depot. Skills: :mod:`.skills`.
"""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import depth_first_order
from scipy.sparse.linalg import eigsh

from .. import _stop
from ..problem.problem import Problem
from ._geometry import planar_coords
from .assignment import balanced_assignment
from .backbone import mst
from .payload import respect_capacity
from .skills import respect_skills
from .split import split_tour

METHODS = ("angle", "kmeans", "mst", "split", "split-max")
#: Lloyd rounds of the balanced k-means.
KMEANS_ROUNDS = 12


def balanced_sizes(problem: Problem) -> np.ndarray:
    """Per-robot target counts: as even as the bounds allow, summing to ``n_targets`` — in
    proportion to the robots' speeds when they differ (a robot twice as fast gets about twice
    the targets).

    Without binding bounds and with equal speeds these are ``⌊n_t/m⌋`` or ``⌈n_t/m⌉`` (the
    larger ones to the first robots). With bounds ``lo ≤ s ≤ hi``: water filling — the
    smallest level ``L`` with ``Σ clip(⌊L·w_k⌋, lo, hi) ≥ n_t`` (``w`` the speeds over their
    smallest), then the first robots that gain at that level get the remainder.

    Returns:
      ``(m,)`` int64.
    """
    lo, hi = problem.bounds
    n_t = problem.n_targets
    lo = lo.astype(np.int64)
    hi = hi.astype(np.int64)
    w = problem.speed / problem.speed.min()

    def sizes(level: float) -> np.ndarray:
        return np.clip(np.floor(level * w + 1e-9).astype(np.int64), lo, hi)

    # Smallest level with sum(sizes) >= n_t (exists: sum(hi) >= n_t). The sizes only change at
    # levels k / w_i: search those.
    steps = np.unique((np.arange(int(hi.max()) + 1)[:, None] / w[None, :]).ravel())
    a, b = 0, steps.size - 1
    while a < b:
        mid = (a + b) // 2
        if sizes(steps[mid]).sum() >= n_t:
            b = mid
        else:
            a = mid + 1
    s = sizes(steps[a - 1]) if a > 0 else np.clip(np.zeros_like(lo), lo, hi)
    room = np.flatnonzero(sizes(steps[a]) > s)
    s[room[: n_t - int(s.sum())]] += 1
    return s.astype(np.int64)


def _check_sizes(problem: Problem, sizes) -> np.ndarray:
    if sizes is None:
        return balanced_sizes(problem)
    s = np.asarray(sizes, dtype=np.int64).reshape(-1)
    m, n_t = problem.n_robots, problem.n_targets
    lo, hi = problem.bounds
    if s.shape != (m,):
        raise ValueError(f"sizes: expected {m} sizes (one per robot), got {s.size}")
    if s.sum() != n_t:
        raise ValueError(f"sizes: must sum to the {n_t} targets, got {int(s.sum())}")
    bad = np.flatnonzero((s < lo) | (s > hi))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"sizes: robot {k} gets {s[k]} targets, outside its bounds [{lo[k]}, {hi[k]}]")
    return s


def partition(problem: Problem, method: str = "angle", seed: int = 0, sizes=None, *, info: bool = False):
    """Split the targets into ``m`` subsets, one per robot.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      method: ``"angle"``, ``"kmeans"``, ``"mst"``, ``"split"`` or ``"split-max"`` (see the
        module docstring).
      seed: seed of the k-means++ initialisation (the other methods are seed-free).
      sizes: optional ``(m,)`` target counts per robot (default :func:`balanced_sizes`).
      info: also return the call's diagnostics: ``{"method", "disconnected_moves"}`` (``mst``'s
        step-3 moves, see the module docstring) and, for ``split`` / ``split-max``, the cut's
        ``"split_total"`` / ``"split_max"`` (length units).
    Returns:
      ``(n,)`` int64 labels: robot index of every target, ``-1`` on depots; with ``info``,
      ``(labels, diagnostics)``.
    Raises:
      ValueError: bad method / sizes, or ``angle`` on an instance without coordinates.
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem: expected a Problem, got {type(problem).__name__}")
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    targets = problem.targets
    diag: dict = {"method": method, "disconnected_moves": 0}
    if method in ("split", "split-max"):  # sizes follow the objective unless given
        given = None if sizes is None else _check_sizes(problem, sizes)
        local = _split(problem, targets, given, diag, minmax=method == "split-max")
    else:
        s = _check_sizes(problem, sizes)
        if method == "angle":
            local = _angle(problem, targets, s)
        elif method == "kmeans":
            local = _kmeans(problem, targets, s, seed)
        else:
            local = _mst_cut(problem, targets, s, diag)
        if problem.mode == "per_robot":
            local = _match_depots(problem, targets, local, s)
    if problem.requires is not None:  # every target to a robot with its skills (priors/skills.py)
        given = None if sizes is None else _check_sizes(problem, sizes)
        local = respect_skills(problem, targets, local, _embedding(problem, targets), given)
    local = respect_capacity(problem, targets, local)  # payloads: each robot within its capacity
    labels = np.full(problem.n, -1, dtype=np.int64)
    labels[targets] = local
    return (labels, diag) if info else labels


# ---------------------------------------------------------------------------------------- angle
def _angle(problem: Problem, targets: np.ndarray, s: np.ndarray) -> np.ndarray:
    xy = planar_coords(problem.instance)
    if xy is None:
        raise ValueError(
            f"method: 'angle' needs coordinates; {problem.instance.name} has explicit weights and no "
            "display coordinates (use method='kmeans' or 'mst')"
        )
    pts = xy[targets]
    centre = xy[problem.depot_list(problem.depots)[0]] if problem.mode == "shared" else pts.mean(0)
    rel = pts - centre
    theta = np.mod(np.arctan2(rel[:, 1], rel[:, 0]), 2 * np.pi)
    radius = np.hypot(rel[:, 0], rel[:, 1])
    order = np.lexsort((np.arange(len(pts)), radius, theta))
    N, m = len(pts), len(s)
    a = theta[order]
    gap = np.diff(a, prepend=a[-1] - 2 * np.pi)  # gap[p]: angle between sorted p-1 and p
    g2 = np.r_[gap, gap]
    P = np.r_[0.0, np.cumsum(g2)]
    starts = np.cumsum(np.r_[0, s[:-1]])  # block offsets
    r = np.arange(N)[:, None]
    st = r + starts[None, :]  # (N, m) start position of each block for rotation r
    span = P[st + s[None, :]] - P[st + 1]  # sum of gaps inside each block
    widest = np.round(span.max(1), 12)
    cut = np.round(gap[st % N].sum(1), 12) if m > 1 else np.zeros(N)
    best = int(np.lexsort((np.arange(N), -cut, widest))[0])
    block = np.repeat(np.arange(m), s)
    local = np.empty(N, dtype=np.int64)
    local[order[(best + np.arange(N)) % N]] = block
    return local


# --------------------------------------------------------------------------------------- kmeans
def _embedding(problem: Problem, targets: np.ndarray) -> np.ndarray:
    inst = problem.instance
    xy = planar_coords(inst)
    if xy is not None:
        return xy[targets]
    # Classical MDS of the target distances: top-2 eigenvectors of -J D² J / 2.
    d = np.asarray(inst.pair(targets[:, None], targets[None, :]), dtype=np.float64)
    N = len(targets)
    j = np.eye(N) - 1.0 / N
    b = -0.5 * j @ (d**2) @ j
    if N > 300:
        w, v = eigsh(b, k=2, which="LA", v0=np.ones(N))
    else:
        w, v = np.linalg.eigh(b)
    top = np.argsort(w)[::-1][:2]
    v = v[:, top]
    big = v[np.argmax(np.abs(v), axis=0), np.arange(v.shape[1])]
    v = v * np.where(big < 0, -1.0, 1.0)  # fix eigenvector signs: deterministic
    return v * np.sqrt(np.maximum(w[top], 0.0))


def _kmeanspp(x: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    N = len(x)
    centres = [int(rng.integers(N))]
    d2 = ((x - x[centres[0]]) ** 2).sum(1)
    for _ in range(1, m):
        tot = d2.sum()
        if tot <= 0:  # fewer distinct points than clusters: pick unused ones
            unused = np.setdiff1d(np.arange(N), centres)
            c = int(rng.choice(unused))
        else:
            c = int(rng.choice(N, p=d2 / tot))
        centres.append(c)
        d2 = np.minimum(d2, ((x - x[c]) ** 2).sum(1))
    return x[centres].astype(np.float64)


def _kmeans(problem: Problem, targets: np.ndarray, s: np.ndarray, seed: int) -> np.ndarray:
    x = _embedding(problem, targets)
    m = len(s)
    if m == 1:
        return np.zeros(len(targets), dtype=np.int64)
    rng = np.random.default_rng(seed)
    centres = _kmeanspp(x, m, rng)
    lab = np.full(x.shape[0], -1, dtype=np.int64)  # no subset yet: the first round differs
    for _ in range(KMEANS_ROUNDS):
        _stop.check()
        cost = ((x[:, None, :] - centres[None, :, :]) ** 2).sum(-1)
        new = balanced_assignment(cost, s)
        if np.array_equal(new, lab):
            break
        lab = new
        for k in range(m):
            centres[k] = x[lab == k].mean(0)
    return lab


# ------------------------------------------------------------------------------------------ mst
def _mst_cut(problem: Problem, targets: np.ndarray, s: np.ndarray, diag: dict) -> np.ndarray:
    inst = problem.instance
    N, m = len(targets), len(s)
    tree = mst(problem, nodes=targets)
    pos = np.full(inst.n, -1, dtype=np.int64)
    pos[targets] = np.arange(N)
    e = pos[tree.edges]  # local ids
    nbrs: list[list[int]] = [[] for _ in range(N)]
    for a, b in e.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    lab = np.full(N, -1, dtype=np.int64)
    alive = np.ones(N, dtype=bool)
    for k in range(m - 1):
        root = int(np.flatnonzero(alive)[0])
        pre, parent = _preorder(nbrs, alive, root)
        size = np.ones(N, dtype=np.int64)
        for v in reversed(pre[1:]):
            size[parent[v]] += size[v]
        tot = len(pre)
        # Spread the error of earlier cuts over the parts still to cut, so it does not all land
        # on the last one.
        carry = tot - int(s[k:].sum())
        want = int(s[k]) + round(carry / (m - k))
        best = None  # (error, prefer-subtree, node)
        for v in pre[1:]:
            for side, sz in ((0, size[v]), (1, tot - size[v])):
                err = abs(sz - want)
                # Leave at least one node per remaining robot.
                if tot - sz < m - 1 - k:
                    continue
                cand = (err, side, v)
                if best is None or cand < best:
                    best = cand
        if best is None:  # a single node left per robot; take the root
            chosen = [root]
        else:
            _, side, v = best
            sub = _subtree(pre, parent, v)
            if side == 0:
                chosen = sub
            else:
                inside = set(sub)
                chosen = [u for u in pre if u not in inside]
        lab[chosen] = k
        alive[chosen] = False
    lab[alive] = m - 1
    return _rebalance(inst, targets, e, lab, s, diag)


def _preorder(nbrs, alive, root):
    parent = {root: -1}
    pre = []
    stack = [root]
    while stack:
        v = stack.pop()
        pre.append(v)
        for u in nbrs[v]:
            if alive[u] and u not in parent:
                parent[u] = v
                stack.append(u)
    par = np.full(len(alive), -1, dtype=np.int64)
    for v, p in parent.items():
        par[v] = p
    return pre, par


def _subtree(pre, parent, v):
    # In preorder a subtree is contiguous: from v until the first node not descending from v.
    i = pre.index(v)
    out = [v]
    inside = {v}
    for u in pre[i + 1 :]:
        if parent[u] in inside:
            inside.add(u)
            out.append(u)
        else:
            break
    return out


def _rebalance(inst, targets, edges, lab, s, diag: dict):
    """Move single nodes between adjacent parts until every part has its wanted size."""
    m = len(s)
    lab = lab.copy()
    while True:
        _stop.check()
        cnt = np.bincount(lab, minlength=m)
        over = np.flatnonzero(cnt > s)
        under = np.flatnonzero(cnt < s)
        if over.size == 0:
            return lab
        if _branch_transfer(edges, lab, s):
            continue
        moves = _leaf_moves(edges, lab, m)  # (part p, part q) -> node movable from p into q
        path = _part_path(moves, set(over.tolist()), set(under.tolist()), m)
        if path is not None:
            for p, q in itertools.pairwise(path):
                v = _leaf_moves(edges, lab, m).get((p, q))
                if v is None:
                    break  # structure changed along the path; recompute from scratch
                lab[v] = q
            continue
        # No connectivity-preserving path: of all leaves of over-full parts, move the one nearest
        # to an under-full part into it (documented fallback; the receiving part may get an
        # island next to it, the giving part stays connected).
        own = _own_degree(edges, lab)
        best = None
        for p in over.tolist():
            src = np.flatnonzero((lab == p) & (own <= 1))
            for q in under.tolist():
                d = _nearest_distance(inst, targets[src], targets[lab == q])
                i = int(np.lexsort((src, d))[0])
                cand = (float(d[i]), int(src[i]), q)
                if best is None or cand < best:
                    best = cand
        assert best is not None  # here some part is over-full (it has a leaf) and one under-full
        lab[best[1]] = best[2]
        diag["disconnected_moves"] += 1


def _branch_transfer(edges, lab, s) -> bool:
    """Move a connected branch of an over-full part into an adjacent under-full part.

    For a tree edge ``(u, v)`` from over-full part ``p`` to under-full part ``q``, the branches
    of ``p`` that contain ``u`` and hang on the rest of ``p`` by one edge can move to ``q`` with
    both parts staying connected. The largest one not exceeding ``min(surplus_p, deficit_q)``
    moves (so the total excess strictly decreases). Returns whether anything moved.
    """
    m, n = len(s), len(lab)
    cnt = np.bincount(lab, minlength=m)
    a, b = edges[:, 0], edges[:, 1]
    la, lb = lab[a], lab[b]
    uv = np.r_[np.c_[a, b][la != lb], np.c_[b, a][la != lb]]
    if uv.size == 0:
        return False
    p_of, q_of = lab[uv[:, 0]], lab[uv[:, 1]]
    limit = np.minimum(cnt[p_of] - s[p_of], s[q_of] - cnt[q_of])
    uv, limit = uv[limit > 0], limit[limit > 0]
    best = None  # (-moved, u, q, nodes)
    for p in np.unique(lab[uv[:, 0]]).tolist():
        inside = (la == p) & (lb == p)
        g = csr_matrix(
            (np.ones(2 * int(inside.sum())), (np.r_[a[inside], b[inside]], np.r_[b[inside], a[inside]])),
            shape=(n, n),
        )
        mine = lab[uv[:, 0]] == p
        rooted = {}  # component root -> (preorder, position, size)
        comp_of = np.full(n, -1, dtype=np.int64)
        for (u, v), lim in zip(uv[mine].tolist(), limit[mine].tolist()):
            if comp_of[u] < 0:
                order, pred = depth_first_order(g, u, directed=False)
                size = np.ones(n, dtype=np.int64)
                for w in order[:0:-1].tolist():
                    size[pred[w]] += size[w]
                pos = np.full(n, -1, dtype=np.int64)
                pos[order] = np.arange(order.size)
                comp_of[order] = u
                rooted[u] = (order, pos, size)
            order, pos, size = rooted[int(comp_of[u])]
            w = order[1:]
            # Cutting edge (w, parent w): u's side is w's subtree if u lies in it, else the rest.
            in_sub = (pos[w] <= pos[u]) & (pos[u] < pos[w] + size[w])
            side = np.where(in_sub, size[w], order.size - size[w])
            ok = np.flatnonzero(side <= lim)
            if ok.size == 0:
                continue
            j = ok[np.lexsort((w[ok], -side[ok]))[0]]
            moved = int(side[j])
            if best is None or (-moved, u, v) < best[:3]:
                blk = order[pos[w[j]] : pos[w[j]] + size[w[j]]]
                nodes = blk if in_sub[j] else np.setdiff1d(order, blk)
                best = (-moved, u, v, nodes)
    if best is None:
        return False
    lab[best[3]] = lab[best[2]]
    return True


def _nearest_distance(inst, src: np.ndarray, dest: np.ndarray) -> np.ndarray:
    """Distance from each ``src`` node to its nearest ``dest`` node (planar proxy if any)."""
    xy = planar_coords(inst)
    if xy is not None:
        from scipy.spatial import cKDTree  # deferred: scipy.spatial, off the solve's import path

        return cKDTree(xy[dest]).query(xy[src], k=1)[0]
    out = np.empty(src.size)
    block = max(1, 2_000_000 // max(dest.size, 1))
    for a in range(0, src.size, block):
        out[a : a + block] = inst.pair(src[a : a + block, None], dest[None, :]).min(1)
    return out


def _own_degree(edges, lab):
    same = lab[edges[:, 0]] == lab[edges[:, 1]]
    return np.bincount(edges[same].ravel(), minlength=len(lab))


def _leaf_moves(edges, lab, m):
    """For each ordered pair of parts (p, q): the smallest node of p that is a leaf of p's
    subtree (at most one neighbour inside p) adjacent to q; p keeps at least one node."""
    own = _own_degree(edges, lab)
    cnt = np.bincount(lab, minlength=m)
    a, b = edges[:, 0], edges[:, 1]
    cross = lab[a] != lab[b]
    v = np.r_[a[cross], b[cross]]
    q = np.r_[lab[b[cross]], lab[a[cross]]]
    ok = (own[v] <= 1) & (cnt[lab[v]] > 1)
    v, q = v[ok], q[ok]
    p = lab[v]
    order = np.lexsort((v, q, p))
    moves = {}
    for pp, qq, vv in zip(p[order].tolist(), q[order].tolist(), v[order].tolist()):
        moves.setdefault((pp, qq), vv)
    return moves


def _part_path(moves, sources, sinks, m):
    """Shortest path of parts from an over-full to an under-full one over the move graph (BFS)."""
    out = {p: [] for p in range(m)}
    for p, q in sorted(moves):
        out[p].append(q)
    prev = {p: None for p in sorted(sources)}
    dq = deque(sorted(sources))
    while dq:
        p = dq.popleft()
        if p in sinks:
            path = [p]
            while prev[path[-1]] is not None:
                path.append(prev[path[-1]])
            return path[::-1]
        for q in out[p]:
            if q not in prev:
                prev[q] = p
                dq.append(q)
    return None


# ------------------------------------------------------------------------------- per-robot depots
def _match_depots(problem: Problem, targets: np.ndarray, local: np.ndarray, s: np.ndarray) -> np.ndarray:
    inst = problem.instance
    dep = np.asarray(problem.depot_list(problem.depots), dtype=np.int64)  # one per robot
    m = len(s)
    part_size = np.bincount(local, minlength=m)
    cost = np.empty((m, m))  # cost[part, robot]
    for p in range(m):
        mem = targets[local == p]
        cost[p] = inst.pair(dep[:, None], mem[None, :]).mean(1)
    big = 1.0 + 2.0 * float(np.abs(cost).max()) * m
    cost = cost + big * (part_size[:, None] != s[None, :])
    from scipy.optimize import (
        linear_sum_assignment,
    )  # deferred: scipy.optimize (0.2 s), per-robot depots only

    rows, cols = linear_sum_assignment(cost)
    robot_of = np.empty(m, dtype=np.int64)
    robot_of[rows] = cols
    return robot_of[local]


# ---------------------------------------------------------------------------------------- split
def _split(problem: Problem, targets: np.ndarray, sizes, diag: dict, minmax: bool = False) -> np.ndarray:
    """Labels (over ``targets``) of the min-sum (``minmax``: min-max) split of the Christofides
    tour (see the module docstring; :func:`~sine_jax.priors.split.split_tour`)."""
    local, best = split_tour(problem, targets, sizes, minmax)
    diag["split_max" if minmax else "split_total"] = best
    return local
