"""What the fleet-constraint tests (skills, payloads, optional targets) share: the brute-force
optimum of a tiny problem under a constraint."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np

import sine_jax as sj


def route_length(p: sj.Problem, k: int, order) -> float:
    """Robot ``k``'s route through ``order`` (its start and end added)."""
    nodes = p.route_nodes(k, list(order))
    return float(p.instance.pair(nodes[:-1], nodes[1:]).sum())


def brute_force(p: sj.Problem, lam: float, keeps: Callable[[list], bool] = lambda parts: True) -> float:
    """The least ``J(λ) − Σ reward visited`` over every assignment of the targets to the robots
    within the size bounds that ``keeps`` (``parts``: each robot's targets) — optional targets
    also to none — each route in its best order (tiny problems only)."""
    t, m = p.targets.tolist(), p.n_robots
    lo, hi = p.bounds
    req = p.required_mask
    best = np.inf
    for lab in itertools.product(range(-1 if not req[t].all() else 0, m), repeat=len(t)):
        if any(k < 0 and req[i] for i, k in zip(t, lab)):
            continue
        parts = [[i for i, k in zip(t, lab) if k == j] for j in range(m)]
        if any(not lo[k] <= len(parts[k]) <= hi[k] for k in range(m)) or not keeps(parts):
            continue
        lengths = [min(route_length(p, k, o) for o in itertools.permutations(parts[k])) for k in range(m)]
        reward = sum(float(p.prize[i]) for i, k in zip(t, lab) if k >= 0)
        best = min(best, lam * sum(lengths) + (1 - lam) * max(lengths) - reward)
    return best
