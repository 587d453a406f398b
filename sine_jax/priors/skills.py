"""Partitions under skills: every target to a robot that may visit it
(:attr:`~sine_jax.Problem.allowed`), every robot within its size bounds.

:func:`respect_skills` takes any method's labels (:func:`sine_jax.priors.partition`) and, where a
target sits with a robot that lacks one of its skills, re-assigns the targets by balanced
k-means rounds with the robots as the clusters, starting from the labels' parts: each round an
exact transportation problem (:func:`~sine_jax.priors.assignment.balanced_assignment`) in which
an ineligible (target, robot) pair costs more than any assignment of eligible ones, with the
sizes the eligible ones allow closest to the labels' own
(:func:`skill_sizes`). Labels that already keep the skills, and
problems without ``requires``, are returned as they are.
"""

from __future__ import annotations

import numpy as np

from .. import _stop
from ..problem.problem import Problem
from ._geometry import planar_coords
from .assignment import balanced_assignment

#: Balanced k-means rounds of the repair (each stops early when the labels repeat).
SKILL_ROUNDS = 12


def skill_sizes(ok: np.ndarray, lo, hi, want=None, must=None) -> np.ndarray | None:
    """``(m,)`` int64 targets per robot of an assignment of targets to robots that keeps
    eligibility (``ok``: ``(m, n_t)`` bool, robot ``k`` may visit target ``j``) and the size
    bounds ``lo ≤ s ≤ hi``, closest to ``want`` (``(m,)``, least ``Σ |s − want|``; any without
    it), or ``None`` where there is none. ``must``: ``(n_t,)`` bool, the targets every
    assignment holds (default all; the others may be left out). An integer program over the
    targets grouped by who may visit them (a transportation problem: its optimum is whole)."""
    from scipy.optimize import LinearConstraint, milp  # deferred: scipy.optimize (0.2 s), skills only

    ok = np.asarray(ok, dtype=bool)
    m, n_t = ok.shape
    must = np.ones(n_t, dtype=bool) if must is None else np.asarray(must, dtype=bool)
    keys, count = np.unique(np.vstack([ok, must[None, :]]).T, axis=0, return_counts=True)
    pairs = [(g, k) for g in range(len(keys)) for k in range(m) if keys[g, k]]
    nx = len(pairs)
    A = np.zeros((len(keys) + m, nx + 2 * m))  # group rows, then size rows (s_k − d⁺ + d⁻)
    for v, (g, k) in enumerate(pairs):
        A[g, v] = A[len(keys) + k, v] = 1.0
    g_lo = np.where(keys[:, m], count, 0)
    rows = [LinearConstraint(A[: len(keys)], g_lo, count), LinearConstraint(A[len(keys) :], lo, hi)]
    c = np.zeros(nx + 2 * m)
    if want is not None:
        size = A[len(keys) :].copy()
        size[:, nx : nx + m] = -np.eye(m)
        size[:, nx + m :] = np.eye(m)
        rows.append(LinearConstraint(size, want, want))
        c[nx:] = 1.0
    res = milp(c, integrality=np.r_[np.ones(nx), np.zeros(2 * m)], constraints=rows)
    if res.x is None:
        return None
    return np.rint(A[len(keys) :, :nx] @ res.x[:nx]).astype(np.int64)


def respect_skills(problem: Problem, targets: np.ndarray, local: np.ndarray, x: np.ndarray, given=None):
    """``local`` (each target's robot, over ``targets``) with every target at a robot that may
    visit it. ``x``: ``(n_t, d)`` the targets' points (the k-means embedding); ``given``: the
    sizes the caller fixed (``ValueError`` when the skills do not allow them), else the sizes
    closest to ``local``'s that the skills and bounds allow.

    Raises:
      ValueError: naming ``sizes`` (given sizes the skills do not allow) or ``requires`` (no
        assignment at all: :class:`~sine_jax.Problem` refuses such problems when built).
    """
    if problem.requires is None:
        return local
    ok = problem.allowed[:, targets].T  # (n_t, m)
    m, n_t = problem.n_robots, targets.size
    if ok[np.arange(n_t), local].all():
        return local
    lo, hi = problem.bounds
    now = np.bincount(local, minlength=m)
    s = skill_sizes(ok.T, lo, hi, want=now if given is None else given)
    if s is None:
        raise ValueError("requires: no assignment of the targets to robots with their skills fits the bounds")
    if given is not None and not np.array_equal(s, given):
        raise ValueError(
            f"sizes: the robots' skills do not allow the sizes {np.asarray(given).tolist()} "
            f"(the closest they allow: {s.tolist()})"
        )
    centres = _centres(problem, x, local, m)
    lab = local
    for _ in range(SKILL_ROUNDS):
        _stop.check()
        cost = ((x[:, None, :] - centres[None, :, :]) ** 2).sum(-1)
        big = 1.0 + 2.0 * n_t * float(cost.max() - cost.min())  # above any eligible assignment's spread
        new = balanced_assignment(cost + big * ~ok, s)
        if np.array_equal(new, lab):
            break
        lab = new
        centres = _centres(problem, x, lab, m)
    if not ok[np.arange(n_t), lab].all():  # the transportation optimum keeps them: a bug otherwise
        raise RuntimeError("partition: the skills repair left a target with a robot that lacks its skills")
    return lab


def _centres(problem: Problem, x: np.ndarray, lab: np.ndarray, m: int) -> np.ndarray:
    """``(m, d)`` each robot's part's mean point (a robot without targets: its start where
    the points are the instance's own coordinates, else the mean of all)."""
    out = np.tile(x.mean(0), (m, 1))
    xy = planar_coords(problem.instance)
    dep = problem.robot_depots
    for k in range(m):
        mine = lab == k
        if mine.any():
            out[k] = x[mine].mean(0)
        elif dep is not None and xy is not None and xy.shape[1] == x.shape[1]:
            out[k] = xy[dep[k]]
    return out
