"""HOST helpers (numpy only) between Problem routes and the device LS form."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..problem.problem import Problem
from .core import LSArrays


def ext_nodes(problem: Problem) -> np.ndarray:
    """``(N,)`` original node of every LS-form node: all nodes, then one depot copy per robot."""
    dep = problem.robot_depots
    base = np.arange(problem.n)
    return base if dep is None else np.concatenate([base, dep])


def build_ls_arrays(problem: Problem, n_cand: int = 10) -> LSArrays:
    """Distances with per-robot depot copies, candidate targets, bounds."""
    orig = ext_nodes(problem)
    N = orig.size
    inst = problem.instance
    D = inst.pair(orig[:, None], orig[None, :]).astype(np.float64)
    np.fill_diagonal(D, 0.0)
    is_target = np.zeros(N, bool)
    is_target[problem.targets] = True
    K = max(1, min(n_cand, problem.n_targets - 1))
    Dm = np.where(is_target[None, :], D, np.inf)
    np.fill_diagonal(Dm, np.inf)
    cand = np.argsort(Dm, axis=1, kind="stable")[:, :K].astype(np.int32)
    lo, hi = problem.bounds
    return LSArrays(
        D=jnp.asarray(D, jnp.float32),
        cand=jnp.asarray(cand),
        is_target=jnp.asarray(is_target),
        lo=jnp.asarray(lo, jnp.int32),
        hi=jnp.asarray(hi, jnp.int32),
    )


def ls_width(problem: Problem) -> int:
    """Slots per route in LS form: the largest allowed route plus the depot copy."""
    _, hi = problem.bounds
    return int(hi.max()) + int(problem.mode != "free")


def to_ls(problem: Problem, routes, width: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Host routes → ``(routes (m, L) int32, cnt (m,) int32)`` in LS form."""
    m, n = problem.n_robots, problem.n
    L = width or ls_width(problem)
    out = np.full((m, L), -1, dtype=np.int32)
    cnt = np.zeros(m, dtype=np.int32)
    dep = problem.robot_depots is not None
    for k, r in enumerate(routes):
        seq = ([n + k] if dep else []) + [int(v) for v in r]
        if len(seq) > L:
            raise ValueError(f"routes[{k}]: {len(seq)} entries exceed the LS width {L}")
        out[k, : len(seq)] = seq
        cnt[k] = len(seq)
    return out, cnt


def from_ls(problem: Problem, routes, cnt) -> list[np.ndarray]:
    """LS form → host routes (depot copies dropped)."""
    routes, cnt = np.asarray(routes), np.asarray(cnt)
    out = []
    for k in range(routes.shape[0]):
        r = routes[k, : cnt[k]].astype(np.int64)
        out.append(r[r < problem.n])
    return out
