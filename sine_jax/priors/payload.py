"""Partitions under payloads: every robot's targets within its capacity
(:attr:`~sine_jax.Problem.demand`, :attr:`~sine_jax.Problem.capacities`).

:func:`respect_capacity` takes any method's labels (:func:`sine_jax.priors.partition`) and, while
some robot carries more than its capacity, hands one of its targets to another robot: the move
(a target of an overloaded robot, a robot with room for it that may visit it and is below its
size bound) that puts the target nearest the receiving robot's other targets (or its start)
compared with its own robot's, as a sweep repair of a capacitated clustering does. Where no
single move is left, the targets are packed afresh by first-fit decreasing (heaviest first,
each to the nearest robot with room); where the fleet cannot carry the optional targets too,
those that fit nowhere go past a capacity, for the search to drop. Labels that already keep
the capacities, and problems whose payload is no more than a size bound
(:func:`~sine_jax.problem.constraints.general_payload`), are returned as they are.
"""

from __future__ import annotations

import numpy as np

from .. import _stop
from ..problem.constraints import RTOL, general_payload
from ..problem.problem import Problem


def respect_capacity(problem: Problem, targets: np.ndarray, local: np.ndarray) -> np.ndarray:
    """``local`` (``(n_t,)`` robot of each of ``targets``) with every robot's load within its
    capacity, the size bounds and the robots' skills kept (module docstring).

    Raises:
      ValueError: naming ``demands``, where neither the repair nor first-fit decreasing finds
        an assignment within the capacities (the problem's own checks refuse the plainly
        impossible ones: :class:`~sine_jax.Problem`).
    """
    if not general_payload(problem):
        return local
    m = problem.n_robots
    q = problem.demand[targets]
    cap = problem.capacities * (1 + RTOL)
    local = np.asarray(local, dtype=np.int64).copy()
    if np.all(np.bincount(local, weights=q, minlength=m) <= cap):
        return local
    d = _distances(problem, targets)
    ok = problem.allowed[:, targets]  # (m, n_t) skills
    got = _repair(problem, q, cap, d, ok, local)
    if got is None:
        got = _first_fit(problem, q, cap, d, ok)
    optional = ~problem.required_mask[targets]
    if got is None and optional.any():  # the fleet cannot carry every optional target too
        got = _first_fit(problem, q, cap, d, ok, overflow=optional)
    if got is None:
        raise ValueError(
            f"demands: found no assignment of the {len(targets)} targets to the {m} robots within their "
            f"capacities {problem.capacities.tolist()} (the demands sum to {float(q.sum()):.6g}; "
            "repair and first-fit decreasing both failed): give a partition or more capacity"
        )
    return got


def _distances(problem: Problem, targets: np.ndarray) -> np.ndarray:
    """``(n_t, n_t + m)``: each target's distance to every target, then to each robot's start
    (``inf`` on free cycles: no start)."""
    D = problem.instance.distance_matrix()
    starts = problem.robot_depots
    to_start = (
        np.full((len(targets), problem.n_robots), np.inf)
        if starts is None
        else D[np.ix_(targets, np.asarray(starts, dtype=np.int64))]
    )
    return np.hstack([D[np.ix_(targets, targets)], to_start])


def _far(d: np.ndarray) -> float:
    """A distance beyond every finite one of ``d``: what :func:`_near_col` gives where a robot
    has neither a target nor a start."""
    fin = d[np.isfinite(d)]
    return 2.0 * (fin.max() if fin.size else 0.0) + 1.0


def _near_col(d: np.ndarray, local: np.ndarray, k: int, far: float) -> np.ndarray:
    """``(n_t,)``: each target's distance to the nearest other target of robot ``k``, or to its
    start where that is nearer (``far`` where it has neither)."""
    n_t = local.size
    out = d[:, n_t + k].copy()
    mine = np.flatnonzero(local == k)
    if mine.size:
        dk = d[:, mine].copy()
        dk[mine, np.arange(mine.size)] = np.inf  # not itself
        out = np.minimum(out, dk.min(axis=1))
    return np.where(np.isfinite(out), out, far)


def _repair(problem: Problem, q, cap, d, ok, local) -> np.ndarray | None:
    """The move-by-move repair (module docstring); ``None`` where no move is left."""
    m = problem.n_robots
    lo, hi = problem.bounds
    load = np.bincount(local, weights=q, minlength=m)
    count = np.bincount(local, minlength=m)
    far = _far(d)
    near = np.stack([_near_col(d, local, k, far) for k in range(m)], axis=1)  # (n_t, m)
    for _ in range(4 * q.size):
        _stop.check()
        over = load > cap
        if not over.any():
            return local
        own = near[np.arange(q.size), local]
        src = over[local] & (count[local] > lo[local]) & (q > 0)  # (n_t,) targets that may leave
        dst = ok.T & (count < hi)[None, :] & (load[None, :] + q[:, None] <= cap[None, :])  # (n_t, m)
        dst[np.arange(q.size), local] = False
        cost = np.where(src[:, None] & dst, near - own[:, None], np.inf)
        if not np.isfinite(cost).any():
            return None
        j, r = np.unravel_index(int(np.argmin(cost)), cost.shape)
        k = local[j]
        load[k] -= q[j]
        load[r] += q[j]
        count[k] -= 1
        count[r] += 1
        local[j] = r
        # only robots k and r changed: r gains j (not nearer to itself), k is read afresh
        keep = near[j, r]
        near[:, r] = np.minimum(near[:, r], d[:, j])
        near[j, r] = keep
        near[:, k] = _near_col(d, local, k, far)
    return None


def _first_fit(problem: Problem, q, cap, d, ok, overflow=None) -> np.ndarray | None:
    """First-fit decreasing: heaviest target first, each to the robot with room (capacity, size
    bound, skills) whose targets so far (or start) lie nearest; ``None`` where one fits nowhere
    or a robot ends below its least size. ``overflow``: ``(n_t,)`` bool, targets (the optional
    ones) placed after all the others, each where it fits or else past a capacity, on the
    nearest robot below its size bound — the search drops what does not fit
    (:func:`sine_jax.local_search.ils.shed`)."""
    m = problem.n_robots
    lo, hi = problem.bounds
    n_t = q.size
    local = np.full(n_t, -1, dtype=np.int64)
    load, count = np.zeros(m), np.zeros(m, dtype=np.int64)
    near = d[:, n_t:].copy()
    late = np.zeros(n_t, dtype=bool) if overflow is None else np.asarray(overflow, dtype=bool)
    for j in np.lexsort((-q, late)):  # the others first, heaviest first within each
        room = ok[:, j] & (count < hi) & (load + q[j] <= cap)
        if not room.any() and late[j]:
            room = ok[:, j] & (count < hi)
        if not room.any():
            return None
        r = int(np.argmin(np.where(room, np.where(np.isfinite(near[j]), near[j], 0.0), np.inf)))
        local[j] = r
        load[r] += q[j]
        count[r] += 1
        near[:, r] = np.minimum(near[:, r], d[:, j])
    return local if np.all(count >= lo) else None
