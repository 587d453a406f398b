"""Shape buckets and the slot map: which global node each slot of each robot's block holds
(:class:`Layout`), for a fixed partition (:func:`build_layout`) or joint allocation
(:func:`build_joint_layout`), and the seed-tour orders of the blocks (:func:`block_order`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import priors
from ..priors.partitions import balanced_sizes
from ..problem.problem import Problem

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


def _in_order(problem: Problem, nodes: np.ndarray, order: np.ndarray | None) -> np.ndarray:
    """``nodes`` sorted by their position in ``order`` (a permutation of all nodes; None = ids)."""
    if order is None:
        return np.sort(nodes)
    rank = np.empty(problem.n, dtype=np.int64)
    rank[np.asarray(order)] = np.arange(problem.n)
    return nodes[np.argsort(rank[nodes], kind="stable")]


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
    if (dep := problem.robot_depots) is not None:
        members[:, W - 1] = dep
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
    dep = problem.robot_depots
    for k, g in enumerate(groups):
        members[k, : len(g)] = g
        if dep is not None:
            members[k, W - 1] = dep[k]
    return Layout(
        members=members,
        size=np.array([len(g) for g in groups]),
        width=W,
        has_depot=has_depot,
        bucketed=bucketed,
    )
