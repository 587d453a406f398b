"""Route lengths, total, max, the load-aware objective J(λ, μ), overlap and validation.

Host versions work on a list of ``m`` numpy route arrays; device versions (``*_padded``) work
on the fixed-shape representation used by the colony:

* ``routes``: ``(m, L)`` int32 node ids, ``-1`` in unused slots (slots ``>= count[k]``);
* ``anchor``: ``(m,)`` int32 — the robot's depot, or ``-1`` for free cycles.

A route's length is ``d(a, r_0) + Σ d(r_t, r_{t+1}) + d(r_last, a)`` with ``a`` the depot;
a free cycle closes ``r_last → r_0``. The objective of the paper (eq. J') is
``J = λ·Σ_k L_k + (1−λ)·max_k L_k + μ·Σ_{k<l} S(P_k, P_l)``, with ``S`` the number of undirected
edges two routes share (depot edges included, self-loops excluded).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from .problem.problem import Problem, as_routes


def check_lam_mu(lam, mu) -> None:
    """Raise ``ValueError`` unless ``0 <= λ <= 1`` and ``μ >= 0`` (scalars or arrays)."""
    lam_a = np.asarray(lam, dtype=np.float64)
    mu_a = np.asarray(mu, dtype=np.float64)
    if not np.all(np.isfinite(lam_a)) or np.any((lam_a < 0) | (lam_a > 1)):
        raise ValueError(f"lam: must lie in [0, 1], got {lam!r}")
    if not np.all(np.isfinite(mu_a)) or np.any(mu_a < 0):
        raise ValueError(f"mu: must be >= 0, got {mu!r}")


# ---------------------------------------------------------------------------------- host
@dataclass(frozen=True)
class Evaluation:
    """Scores of one solution. ``lengths`` is ``(m,)``."""

    lengths: np.ndarray
    total: float
    max: float
    objective: float
    overlap: int
    lam: float
    mu: float


def validate(problem: Problem, routes: Sequence) -> list[np.ndarray]:
    """Check that ``routes`` is a feasible solution of ``problem``; return them normalised.

    Feasible: ``n_robots`` routes, each non-empty, no depot inside a route, every target
    visited exactly once, and each route's size within the problem's bounds.

    Raises:
      ValueError: naming the route or node at fault.
    """
    if isinstance(routes, np.ndarray) and routes.ndim == 1:
        raise ValueError("routes: expected a list of m routes, got a single 1-D array")
    rs = as_routes(routes)
    m = problem.n_robots
    if len(rs) != m:
        raise ValueError(f"routes: expected {m} routes (one per robot), got {len(rs)}")
    n = problem.n
    depots = set(Problem.depot_list(problem.depots))
    seen = np.full(n, -1, dtype=np.int64)
    lo, hi = problem.bounds
    for k, r in enumerate(rs):
        if r.size == 0:
            raise ValueError(f"routes[{k}]: route is empty; every robot visits at least one target")
        if r.min() < 0 or r.max() >= n:
            bad = int(r[(r < 0) | (r >= n)][0])
            raise ValueError(f"routes[{k}]: node {bad} out of range [0, {n})")
        for v in r:
            v = int(v)
            if v in depots:
                raise ValueError(f"routes[{k}]: holds depot node {v}; routes list targets only")
            if seen[v] >= 0:
                raise ValueError(f"routes[{k}]: target {v} already visited by routes[{seen[v]}]")
            seen[v] = k
        if not lo[k] <= r.size <= hi[k]:
            raise ValueError(f"routes[{k}]: visits {r.size} targets, outside the bounds [{lo[k]}, {hi[k]}]")
    missing = [int(t) for t in problem.targets if seen[t] < 0]
    if missing:
        raise ValueError(f"routes: target {missing[0]} is not visited ({len(missing)} missing)")
    return rs


def _closed_nodes(problem: Problem, k: int, r: np.ndarray) -> np.ndarray:
    dep = problem.robot_depots
    if dep is None:
        return np.concatenate([r, r[:1]])
    return np.concatenate([[dep[k]], r, [dep[k]]])


def route_lengths(problem: Problem, routes: Sequence) -> np.ndarray:
    """``(m,)`` float64 closed-tour lengths (no validation; see :func:`validate`)."""
    rs = as_routes(routes)
    out = np.zeros(len(rs))
    for k, r in enumerate(rs):
        if r.size == 0:
            continue
        c = _closed_nodes(problem, k, r)
        out[k] = float(problem.instance.pair(c[:-1], c[1:]).sum())
    return out


def overlap(problem: Problem, routes: Sequence) -> int:
    """``Σ_{k<l} S(P_k, P_l)``: undirected edges shared by pairs of routes (self-loops excluded)."""
    rs = as_routes(routes)
    sets = []
    for k, r in enumerate(rs):
        if r.size == 0:
            sets.append(set())
            continue
        c = _closed_nodes(problem, k, r)
        sets.append({(min(a, b), max(a, b)) for a, b in zip(c[:-1].tolist(), c[1:].tolist()) if a != b})
    return int(sum(len(sets[k] & sets[l]) for k in range(len(sets)) for l in range(k + 1, len(sets))))


def objective(lengths, lam: float = 1.0, mu: float = 0.0, overlap_count=0.0):
    """``J = λ·Σ L + (1−λ)·max L + μ·S`` for ``lengths`` with robots on the last axis."""
    return lam * lengths.sum(-1) + (1.0 - lam) * lengths.max(-1) + mu * overlap_count


def evaluate(problem: Problem, routes: Sequence, lam: float = 1.0, mu: float = 0.0, check: bool = True) -> Evaluation:
    """Score a solution: lengths, total, max, objective ``J(λ, μ)`` and overlap.

    Args:
      problem: the problem.
      routes: ``m`` integer arrays of targets (closed implicitly; depots excluded).
      lam: weight ``λ ∈ [0, 1]`` of the total against the max.
      mu: overlap penalty ``μ >= 0``.
      check: validate the solution first (raises ``ValueError`` when infeasible).
    Returns:
      an :class:`Evaluation`.
    """
    check_lam_mu(lam, mu)
    rs = validate(problem, routes) if check else as_routes(routes)
    lengths = route_lengths(problem, rs)
    ov = overlap(problem, rs)
    return Evaluation(
        lengths=lengths,
        total=float(lengths.sum()),
        max=float(lengths.max()) if lengths.size else 0.0,
        objective=float(objective(lengths, lam, mu, ov)),
        overlap=ov,
        lam=float(lam),
        mu=float(mu),
    )


# ---------------------------------------------------------------------------------- device
def pad_routes(problem: Problem, routes: Sequence, width: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Host routes → ``(routes (m, L) int32 with -1 padding, anchor (m,) int32)``."""
    rs = as_routes(routes)
    width = width or max(1, max(r.size for r in rs))
    out = np.full((len(rs), width), -1, dtype=np.int32)
    for k, r in enumerate(rs):
        out[k, : r.size] = r
    dep = problem.robot_depots
    anchor = np.full(len(rs), -1, dtype=np.int32) if dep is None else dep.astype(np.int32)
    return out, anchor


def unpad_routes(routes) -> list[np.ndarray]:
    """``(m, L)`` padded routes → list of ``m`` int64 arrays."""
    r = np.asarray(routes)
    return [row[row >= 0].astype(np.int64) for row in r]


def _filled(routes: jax.Array, anchor: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Replace padding by the anchor (depot, or the first node of a free cycle)."""
    a = jnp.where(anchor >= 0, anchor, jnp.maximum(routes[:, 0], 0))  # (m,)
    filled = jnp.where(routes >= 0, routes, a[:, None])  # (m, L)
    return filled, a


def route_lengths_padded(dist: jax.Array, routes: jax.Array, anchor: jax.Array) -> jax.Array:
    """``(m,)`` lengths of padded routes on device. ``dist`` is ``(n, n)``.

    Padding is replaced by the anchor, so padded slots contribute ``d(a, a) = 0``; an empty
    route has length 0.
    """
    filled, a = _filled(routes, anchor)
    closed = jnp.concatenate([a[:, None], filled, a[:, None]], axis=1)  # (m, L + 2)
    legs = dist[closed[:, :-1], closed[:, 1:]]  # (m, L + 1)
    return legs.sum(-1)


def overlap_padded(routes: jax.Array, anchor: jax.Array, n: int) -> jax.Array:
    """``Σ_{k<l} S(P_k, P_l)`` on device for padded routes (int32 scalar)."""
    m = routes.shape[0]
    filled, a = _filled(routes, anchor)
    closed = jnp.concatenate([a[:, None], filled, a[:, None]], axis=1)
    u, v = closed[:, :-1], closed[:, 1:]
    key = jnp.minimum(u, v) * n + jnp.maximum(u, v)  # (m, L + 1)
    big = jnp.iinfo(jnp.int32).max
    key = jnp.where(u == v, big, key)  # self-loops (padding) never count
    key = jnp.sort(key, axis=1)
    dup = jnp.concatenate([jnp.zeros((m, 1), bool), key[:, 1:] == key[:, :-1]], axis=1)
    key = jnp.where(dup, big, key).reshape(-1)  # each robot's edges counted once
    key = jnp.sort(key)
    idx = jnp.arange(key.shape[0])
    start = jnp.concatenate([jnp.array([True]), key[1:] != key[:-1]])
    run_start = jax.lax.cummax(jnp.where(start, idx, 0))
    within = jnp.where(key == big, 0, idx - run_start)  # earlier equal keys in the run
    return within.sum().astype(jnp.int32)


def evaluate_padded(dist, routes, anchor, lam=1.0, mu=0.0):
    """Device scores: ``(lengths (m,), total, max, objective, overlap)``."""
    lengths = route_lengths_padded(dist, routes, anchor)
    ov = overlap_padded(routes, anchor, dist.shape[0])
    obj = objective(lengths, lam, mu, ov)
    return lengths, lengths.sum(), lengths.max(), obj, ov
