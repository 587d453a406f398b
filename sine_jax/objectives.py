"""Route lengths, total, max, the load-aware objective J(λ, μ), overlap and validation.

Host versions work on a list of ``m`` numpy route arrays; the device versions
(:func:`tour_lengths`, :func:`device_objective`) on the colony's block form of local tours.
:func:`j_lambda` is the one formula of the trade-off, used by both and by the local search.

A route's length is ``d(a, r_0) + Σ d(r_t, r_{t+1}) + d(r_last, e)`` with ``a`` the robot's
start and ``e`` its end (``a`` again on closed routes; no last leg on an open path); a free
cycle closes ``r_last → r_0`` (:meth:`Problem.route_nodes`). With robot speeds ``v_k`` the
trade-off is over times ``L_k / v_k``. The objective of the paper (eq. J') is
``J = λ·Σ_k L_k + (1−λ)·max_k L_k + μ·Σ_{k<l} S(P_k, P_l)``, with ``S`` the number of undirected
edges two routes share (depot edges included, self-loops excluded).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from .problem.constraints import RTOL, schedule
from .problem.problem import Problem, as_routes


def _numbers(name: str, value) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None


def check_lam_mu(lam, mu) -> None:
    """Raise ``ValueError`` unless ``0 <= λ <= 1`` and ``μ >= 0`` (scalars or arrays)."""
    lam_a, mu_a = _numbers("lam", lam), _numbers("mu", mu)
    if not np.all(np.isfinite(lam_a)) or np.any((lam_a < 0) | (lam_a > 1)):
        raise ValueError(f"lam: must lie in [0, 1], got {lam!r}")
    if not np.all(np.isfinite(mu_a)) or np.any(mu_a < 0):
        raise ValueError(f"mu: must be >= 0, got {mu!r}")


# ---------------------------------------------------------------------------------- host
@dataclass(frozen=True)
class Evaluation:
    """Scores of one solution. ``lengths`` is ``(m,)``; ``times`` ``(m,)`` is each route's time,
    what ``objective`` weighs: ``lengths`` over the robots' speeds (equal to ``lengths`` at
    speed 1), plus its dwell times and its waiting for windows to open when the problem has
    ``service`` or ``windows``.

    With the fleet's constraints (:mod:`sine_jax.problem.constraints`): ``waiting`` ``(m,)`` the
    time each route waits (``None`` without windows), ``loads`` ``(m,)`` the demands each
    carries (``None`` without demands), ``prize`` the rewards collected (subtracted in
    ``objective``), and ``violations`` why the routes break the problem's constraints (late
    arrivals, overloads, skills, required targets skipped; empty when they keep them — always,
    when the evaluation checked them)."""

    lengths: np.ndarray
    total: float
    max: float
    objective: float
    overlap: int
    lam: float
    mu: float
    times: np.ndarray | None = None
    waiting: np.ndarray | None = None
    loads: np.ndarray | None = None
    prize: float = 0.0
    violations: tuple[str, ...] = ()

    @property
    def feasible(self) -> bool:
        """No constraint is broken (:attr:`violations` is empty)."""
        return not self.violations


def validate(problem: Problem, routes: Sequence, check_range: bool = True) -> list[np.ndarray]:
    """Check that ``routes`` is a feasible solution of ``problem``; return them normalised.

    Feasible: ``n_robots`` routes, each non-empty, no depot (or end node) inside a route, every
    target visited at most once and every required one (all, without ``required``) once, each
    route's size within the problem's bounds, its length within the robot's ``max_length``
    (relative tolerance 1e-9; ``check_range=False``: not checked), and the fleet's constraints
    kept (:func:`constraint_violations`: windows, capacities, skills).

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
    depots = set(problem.fixed_nodes)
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
    missing = _skipped(problem, seen >= 0)
    if missing:
        what = "target" if problem.required is None else "required target"
        raise ValueError(f"routes: {what} {missing[0]} is not visited ({len(missing)} missing)")
    if check_range and problem.max_length is not None:
        over = range_excess(problem, route_lengths(problem, rs))
        if np.any(over > 0):
            k = int(np.argmax(over))
            lim = problem.length_limit[k]
            raise ValueError(
                f"routes[{k}]: length {lim + over[k]:.6g} exceeds the robot's max_length {lim:.6g}"
            )
    broken = constraint_violations(problem, rs)
    if broken:
        raise ValueError(broken[0])
    return rs


def _skipped(problem: Problem, visited: np.ndarray) -> list[int]:
    """The required targets not in ``visited`` (``(n,)`` bool)."""
    t = problem.targets
    return [int(i) for i in t[~visited[t] & problem.required_mask[t]]]


def constraint_violations(problem: Problem, routes: Sequence) -> list[str]:
    """Why ``routes`` (``m`` target arrays, in range) break the fleet's constraints: a target
    whose required skills its robot lacks, a route whose demands exceed its robot's capacity, an
    arrival after a window's closing (a target's, or the end's) — ``"routes[k]: …"`` messages,
    empty when every constraint is kept (tolerance relative 1e-9). Routes, sizes and ranges are
    :func:`validate`'s."""
    rs = as_routes(routes)
    out = []
    if problem.requires is not None:
        ok = problem.allowed
        for k, r in enumerate(rs):
            bad = r[~ok[k, r]]
            if bad.size:
                need = sorted(problem.requires[int(bad[0])])
                out.append(
                    f"routes[{k}]: target {int(bad[0])} needs the skills {need}, which robot {k} lacks"
                )
    if problem.demands is not None:
        q, cap = problem.demand, problem.capacities
        for k, r in enumerate(rs):
            load = float(q[r].sum())
            if load > cap[k] * (1 + RTOL):
                out.append(
                    f"routes[{k}]: carries demands {load:.6g}, above robot {k}'s capacity {cap[k]:.6g}"
                )
    if problem.windows is not None:
        for k, r in enumerate(rs):
            if r.size:
                out.extend(_lateness(problem, k, r))
    return out


def _lateness(problem: Problem, k: int, r: np.ndarray) -> list[str]:
    """Route ``k``'s first late arrival, as a message (none when it keeps every window)."""
    nodes = problem.route_nodes(k, r)
    sch = schedule(problem, k, r, nodes)
    w = problem.time_windows
    closing = np.append(w[r, 1], w[nodes[-1], 1])
    late = sch.late > RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(closing), closing, 1.0)))
    if not late.any():
        return []
    j = int(np.argmax(late))
    if j < r.size:
        i, t = int(r[j]), sch.arrival[j]
        return [
            f"routes[{k}]: arrives at target {i} at {t:.6g}, after its window [{w[i, 0]:.6g}, {w[i, 1]:.6g}]"
        ]
    e = int(nodes[-1])
    return [
        f"routes[{k}]: back at its end (node {e}) at {sch.finish:.6g}, "
        f"after its window closes at {w[e, 1]:.6g}"
    ]


def route_times(
    problem: Problem, routes: Sequence, lengths: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None]:
    """``(times, waiting)``: each route's time — ``lengths`` over the speeds, plus the dwell
    times and the waiting for windows with ``service`` / ``windows`` — and ``(m,)`` waiting
    (``None`` without windows)."""
    if problem.service is None and problem.windows is None:
        return np.asarray(lengths) / problem.speed, None
    rs = as_routes(routes)
    times, waiting = np.zeros(len(rs)), np.zeros(len(rs))
    for k, r in enumerate(rs):
        if r.size:
            sch = schedule(problem, k, r, problem.route_nodes(k, r))
            times[k], waiting[k] = sch.duration, sch.waiting
    return times, (waiting if problem.windows is not None else None)


def range_excess(problem: Problem, lengths: np.ndarray) -> np.ndarray:
    """``(m,)`` how far each route's length goes past its ``max_length`` (0 within it, up to
    a relative 1e-9)."""
    lim = problem.length_limit
    over = np.asarray(lengths, dtype=np.float64) - lim
    return np.where(over > 1e-9 * np.where(np.isfinite(lim), lim, 1.0), over, 0.0)


def route_lengths(problem: Problem, routes: Sequence) -> np.ndarray:
    """``(m,)`` float64 closed-tour lengths (no validation; see :func:`validate`)."""
    rs = as_routes(routes)
    out = np.zeros(len(rs))
    for k, r in enumerate(rs):
        if r.size == 0:
            continue
        c = problem.route_nodes(k, r)
        out[k] = float(problem.instance.pair(c[:-1], c[1:]).sum())
    return out


def overlap(problem: Problem, routes: Sequence) -> int:
    """``Σ_{k<l} S(P_k, P_l)``: undirected edges shared by pairs of routes (self-loops excluded)."""
    rs = as_routes(routes)
    sets: list[set[tuple[int, int]]] = []
    for k, r in enumerate(rs):
        if r.size == 0:
            sets.append(set())
            continue
        c = problem.route_nodes(k, r)
        sets.append({(min(a, b), max(a, b)) for a, b in zip(c[:-1].tolist(), c[1:].tolist()) if a != b})
    return int(sum(len(sets[k] & sets[l]) for k in range(len(sets)) for l in range(k + 1, len(sets))))


def j_lambda(lengths, lam):
    """``J(λ) = λ·Σ_k L_k + (1−λ)·max_k L_k`` over the last axis — the one place the trade-off
    is written; numpy (host, float64) and jax (device, float32) arrays alike."""
    return lam * lengths.sum(-1) + (1.0 - lam) * lengths.max(-1)


def objective(lengths, lam: float = 1.0, mu: float = 0.0, overlap_count=0.0):
    """``J = λ·Σ L + (1−λ)·max L + μ·S`` for ``lengths`` with robots on the last axis."""
    return j_lambda(lengths, lam) + mu * overlap_count


def evaluate(
    problem: Problem,
    routes: Sequence,
    lam: float = 1.0,
    mu: float = 0.0,
    check: bool = True,
    check_range: bool = True,
) -> Evaluation:
    """Score a solution: lengths, total, max, objective ``J(λ, μ)`` and overlap.

    Args:
      problem: the problem.
      routes: ``m`` integer arrays of targets (starts and ends implicit; depots excluded).
      lam: weight ``λ ∈ [0, 1]`` of the total against the max.
      mu: overlap penalty ``μ >= 0``.
      check: validate the solution first (raises ``ValueError`` when infeasible).
      check_range: with ``check``, a route past its robot's ``max_length`` is infeasible too.
    Returns:
      an :class:`Evaluation`: ``J(λ, μ)`` over the route times, less the rewards collected;
      without ``check``, its ``violations`` say which of the fleet's constraints the routes
      break (windows, capacities, skills, required targets skipped).
    """
    check_lam_mu(lam, mu)
    for name, v in (("lam", lam), ("mu", mu)):
        if np.ndim(v):
            raise ValueError(f"{name}: expected one number, got {v!r}")
    rs = validate(problem, routes, check_range) if check else as_routes(routes)
    lengths = route_lengths(problem, rs)
    times, waiting = route_times(problem, rs, lengths)
    ov = overlap(problem, rs)
    prize, violations = 0.0, tuple[str, ...]()
    if problem.constraints:
        visited = np.zeros(problem.n, dtype=bool)
        for r in rs:
            visited[r[(r >= 0) & (r < problem.n)]] = True
        prize = float(problem.prize[visited].sum())
        if not check:
            skipped = [f"routes: required target {t} is not visited" for t in _skipped(problem, visited)]
            violations = (*constraint_violations(problem, rs), *skipped[:1])
    loads = np.array([problem.demand[r].sum() for r in rs]) if problem.demands is not None else None
    return Evaluation(
        lengths=lengths,
        total=float(lengths.sum()),
        max=float(lengths.max()) if lengths.size else 0.0,
        objective=float(objective(times, lam, mu, ov)) - prize,
        overlap=ov,
        lam=float(lam),
        mu=float(mu),
        times=times,
        waiting=waiting,
        loads=loads,
        prize=prize,
        violations=violations,
    )


# ---------------------------------------------------------------------------------- device
# The colony's block form: ``tours (..., m, W)`` int32 local slots, ``-1`` padding, closed
# implicitly; ``arrays.dist (m, W, W)`` the block distances (see :mod:`sine_jax.layout`).
def closed_legs(tours: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Edge endpoints ``(u, v)`` of the closed cycles of local tours ``(..., W)``.

    Padding (``-1``) is replaced by the start slot, so padded legs are self-loops
    ``(s, s)`` of length 0, and the last real slot closes back to the start.
    """
    first = tours[..., :1]
    f = jnp.where(tours >= 0, tours, first)
    return f, jnp.concatenate([f[..., 1:], first], axis=-1)


def tour_lengths(tours: jax.Array, arrays) -> jax.Array:
    """``(..., m)`` closed lengths of local tours ``(..., m, W)`` (depot legs included);
    ``arrays`` is anything with the block distances ``dist (m, W, W)``."""
    u, v = closed_legs(tours)
    m = tours.shape[-2]
    k = jnp.arange(m)[:, None]
    return arrays.dist[k, u, v].sum(-1)


#: Device range limits are shrunk by this relative margin, so that a route the float32 device
#: code keeps within its limit is within it in the host's float64 evaluation too.
RANGE_MARGIN = 1e-5
#: Weight of the range penalty: ``J + RANGE_PENALTY · Σ_k L_k · Σ_k max(0, L_k/R_k − 1)``, so a
#: route 1 % past its limit costs ten times the solution's total (times on device).
RANGE_PENALTY = 1e3


def device_limit(problem: Problem) -> np.ndarray:
    """``(m,)`` float64 limit on each robot's time ``L_k / v_k`` on device: ``max_length / v``
    less :data:`RANGE_MARGIN`, ``inf`` without a range."""
    return problem.length_limit / problem.speed * (1.0 - RANGE_MARGIN)


def range_penalty(times: jax.Array, limit: jax.Array) -> jax.Array:
    """The penalty of routes past their limits (robots on the last axis; 0 within them)."""
    rel = jnp.maximum(times / limit - 1.0, 0.0).sum(-1)
    return RANGE_PENALTY * rel * times.sum(-1)


def eps_limit(limit: jax.Array | None, eps) -> jax.Array:
    """The range limit ``(m,)`` (or ``None``) tightened to the ε-constraint ``eps`` (most time
    per route, ``Params.eps``; ``inf``: none), less :data:`RANGE_MARGIN` as the range is."""
    e = jnp.asarray(eps, jnp.float32) * (1.0 - RANGE_MARGIN)
    return e if limit is None else jnp.minimum(limit, e)


def device_objective(lengths: jax.Array, params, limit: jax.Array | None = None) -> jax.Array:
    """J(λ) of ``lengths`` (robots on the last axis; times, in the block form) with
    ``λ = params.lam``, plus :func:`range_penalty` past ``limit`` (``(m,)``, e.g.
    ``arrays.limit``) and past the ε-constraint ``params.eps`` where the family has one (a
    route within both adds exactly 0). Overlap is 0 by construction on device: partitioned
    tours share no target, so they share no edge."""
    j = j_lambda(lengths, params.lam)
    if getattr(params, "eps", None) is not None:
        limit = eps_limit(limit, params.eps)
    return j if limit is None else j + range_penalty(lengths, limit)
