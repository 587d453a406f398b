"""HOST helpers (numpy only) between Problem routes and the device LS form."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .. import _device, _stop
from ..objectives import device_limit
from ..problem.constraints import general_payload
from ..problem.problem import PAIR_CHUNK, Problem, slot_distances
from .core import LSArrays


def ext_nodes(problem: Problem) -> np.ndarray:
    """``(N,)`` original node of every LS-form node: all nodes, then one depot copy per robot."""
    dep = problem.robot_depots
    base = np.arange(problem.n)
    return base if dep is None else np.concatenate([base, dep])


def slot_ls_arrays(
    problem: Problem,
    nodes: np.ndarray,
    is_target: np.ndarray,
    block: np.ndarray | None = None,
    n_cand: int = 10,
    max_route: int | None = None,
    capacity: int | None = None,
    end_of: np.ndarray | None = None,
    points=None,
) -> LSArrays:
    """:class:`LSArrays` over LS nodes that stand for ``nodes`` (``(N,)`` original node of each,
    ``-1`` = a padding slot: distance 0 to everything).

    Candidates: the ``n_cand`` nearest targets of each node within its ``block`` (``(N,)``
    labels; default one block), nearest first; where a block has too few, the node itself
    (which every move family rejects). ``capacity``: targets a block can hold (a bucketed
    layout's, :func:`sine_jax.layout.bucket`), so that the candidate lists' length follows it
    rather than the largest block's actual size (default). Size bounds from the problem,
    ``hi`` capped at ``max_route`` targets when given. ``end_of``: ``(N,)`` the robot whose
    start (depot copy) each LS node is, ``-1`` elsewhere (arriving there = arriving at that
    robot's end: :func:`~sine_jax.problem.problem.slot_distances`); speeds and range limits
    from the problem (:func:`~sine_jax.objectives.device_limit`).

    ``points``: ``(D, nearest)`` to use instead of the ``(N, N)`` matrix — ``D`` the distances
    computed from coordinates (:func:`sine_jax.layout.point_distances`, closed routes) and
    ``nearest(ls_nodes_of_targets, query_ls_nodes, k)`` the ``k`` nearest of the first among
    the second's, nearest first, ties by LS node (:func:`sine_jax.layout.nearest_slots`).
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    N = nodes.size
    block = np.zeros(N, np.int64) if block is None else np.asarray(block)
    per_block = np.bincount(block[is_target], minlength=int(block.max()) + 1)
    K = max(1, min(n_cand, (int(per_block.max()) if capacity is None else int(capacity)) - 1))
    if points is not None:
        D_dev, nearest = points
        cand = np.tile(np.arange(N, dtype=np.int64)[:, None], (1, K))
        for b in range(per_block.size):
            _stop.check()
            t = np.flatnonzero(is_target & (block == b))
            q = np.flatnonzero((block == b) & (nodes >= 0))
            if t.size > 1 or (t.size == 1 and q.size > 1):
                near = nearest(t, q, K)
                cand[q, : near.shape[1]] = near
        return _ls_arrays(problem, D_dev, cand, None, is_target, max_route, nodes)
    D = slot_distances(problem, nodes, np.full(N, -1) if end_of is None else end_of)
    # Nearest targets of the same block, row chunk by row chunk (no (N, N) temporaries).
    cand = np.empty((N, K), dtype=np.int64)
    step = max(1, PAIR_CHUNK // max(N, 1))
    for s in range(0, N, step):
        _stop.check()
        rows = np.arange(s, min(s + step, N))
        Dm = np.where(is_target[None, :] & (block[rows, None] == block[None, :]), D[rows], np.inf)
        Dm[rows - s, rows] = np.inf
        c = np.argsort(Dm, axis=1, kind="stable")[:, :K]
        cand[rows] = np.where(np.isfinite(np.take_along_axis(Dm, c, 1)), c, rows[:, None])
    D32 = np.asarray(D, np.float32)
    legs = np.stack([np.take_along_axis(D32, cand, 1), D32[cand, np.arange(N)[:, None]]])
    return _ls_arrays(problem, _device.put(D32), cand, legs, is_target, max_route, nodes)


def slot_allowed(problem: Problem, nodes: np.ndarray) -> np.ndarray | None:
    """``(m, N)`` bool: robot ``k`` may hold the LS node standing for ``nodes[v]`` (its skills
    cover the node's ``requires``; a padding slot ``-1`` and a depot: every robot), or ``None``
    without ``requires`` (:attr:`LSArrays.allowed`)."""
    if problem.requires is None:
        return None
    nodes = np.asarray(nodes, dtype=np.int64)
    return np.where(nodes[None, :] >= 0, problem.allowed[:, np.maximum(nodes, 0)], True)


#: Relative margin below a capacity that the device keeps where demands are not whole numbers.
PAYLOAD_MARGIN = 1e-5


def slot_loads(problem: Problem, nodes: np.ndarray, is_target: np.ndarray):
    """``(load (N,), capacity (m,))`` float64 of LS nodes standing for ``nodes``: each target's
    demand (0 on depot copies and padding) and each robot's capacity — as it is where the
    demands and capacities are whole numbers whose sum float32 holds exactly, else narrowed by
    :data:`PAYLOAD_MARGIN` (the device sums loads in float32), so that a route the device keeps
    within it ``sj.evaluate`` accepts too; ``(None, None)`` where the payload is no more than a
    size bound (:func:`~sine_jax.problem.constraints.general_payload`: :attr:`LSArrays.load`)."""
    if not general_payload(problem):
        return None, None
    nodes = np.asarray(nodes, dtype=np.int64)
    q = problem.demand
    load = np.where(is_target & (nodes >= 0), q[np.maximum(nodes, 0)], 0.0)
    cap = problem.capacities
    fin = np.isfinite(cap)
    whole = np.all(load == np.round(load)) and np.all(cap[fin] == np.round(cap[fin]))
    exact = whole and float(load.sum()) < 2**24
    return load, np.where(fin, cap if exact else cap * (1 - PAYLOAD_MARGIN), np.inf)


def slot_prizes(problem: Problem, nodes: np.ndarray, is_target: np.ndarray):
    """``(optional (N,) bool, prize (N,))`` of LS nodes standing for ``nodes``: the optional
    targets (``required=False``) and their rewards (0 elsewhere); ``(None, None)`` where every
    target is required (:attr:`LSArrays.optional`)."""
    if problem.required is None:
        return None, None
    nodes = np.asarray(nodes, dtype=np.int64)
    safe = np.maximum(nodes, 0)
    optional = is_target & (nodes >= 0) & ~problem.required_mask[safe]
    if not optional.any():
        return None, None
    return optional, np.where(optional, problem.prize[safe], 0.0)


def _ls_arrays(
    problem: Problem, D, cand: np.ndarray, legs, is_target: np.ndarray, max_route, nodes: np.ndarray
) -> LSArrays:
    """The :class:`LSArrays` of distances ``D`` (on device: a matrix or
    :class:`~sine_jax.metric.PointDistances`), candidates ``cand`` and their ``(2, N, K)``
    legs out and back (``None``: read from ``D`` on device), over LS nodes standing for
    ``nodes`` (their skills: :func:`slot_allowed`)."""
    ok = slot_allowed(problem, nodes)
    load, cap = slot_loads(problem, nodes, is_target)
    optional, prize = slot_prizes(problem, nodes, is_target)
    lo, hi = problem.bounds
    if max_route is not None:
        hi = np.minimum(hi, max_route)
    cand_j = _device.put(cand, np.int32)
    if legs is None:  # distances from coordinates: the legs computed on device
        v = jnp.arange(cand.shape[0])[:, None]
        cand_len = jnp.stack([D[v, cand_j], D[cand_j, v]]).astype(jnp.float32)
    else:
        cand_len = _device.put(legs, np.float32)
    return LSArrays(
        D=D,
        cand=cand_j,
        cand_len=cand_len,
        is_target=_device.put(is_target),
        lo=_device.put(lo, np.int32),
        hi=_device.put(hi, np.int32),
        inv_speed=None if problem.speeds is None else _device.put(1.0 / problem.speed, np.float32),
        limit=None if problem.max_length is None else _device.put(device_limit(problem), np.float32),
        allowed=None if ok is None else _device.put(ok),
        load=None if load is None else _device.put(load, np.float32),
        capacity=None if cap is None else _device.put(cap, np.float32),
        optional=None if optional is None else _device.put(optional),
        prize=None if prize is None else _device.put(prize, np.float32),
    )


def build_ls_arrays(problem: Problem, n_cand: int = 10) -> LSArrays:
    """Distances with per-robot depot copies, candidate targets, bounds."""
    orig = ext_nodes(problem)
    is_target = np.zeros(orig.size, bool)
    is_target[problem.targets] = True
    end_of = np.full(orig.size, -1)
    if problem.robot_depots is not None:
        end_of[problem.n :] = np.arange(problem.n_robots)
    return slot_ls_arrays(problem, orig, is_target, n_cand=n_cand, end_of=end_of)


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


def build_colony_ls(problem: Problem, layout, n_cand: int = 10):
    """LS arrays over a colony layout's slots, for ``local_search=`` inside any algorithm.

    Returns ``(ls, ids, slot)``: :class:`LSArrays` over ``N`` LS nodes, ``ids`` ``(m, W)``
    int32 the LS node of every local slot (``-1`` on padding) and ``slot`` ``(N,)`` int32 the
    local slot of every LS node, so a local tour maps to LS form and back elementwise.

    * Fixed partition: LS node ``k·W + s`` = slot ``s`` of block ``k`` (``N = m·W``); robot
      ``k`` can only ever hold its own block, so only moves inside a route make sense and the
      candidates of a node are the nearest targets of its own block.
    * Joint allocation (``layout.joint``): every block holds all ``S`` targets at the same
      slots, so LS node ``s < S`` is target slot ``s`` for every robot and ``S + k`` robot
      ``k``'s depot (``N = S + m`` with depots): moves between robots map back unchanged.
    """
    m, W = layout.members.shape
    S = W - int(layout.has_depot)
    if layout.joint:
        N = S + (m if layout.has_depot else 0)
        nodes = np.concatenate([layout.members[0, :S], layout.members[:, W - 1] if layout.has_depot else []])
        ids = np.broadcast_to(np.arange(W, dtype=np.int32), (m, W)).copy()
        if layout.has_depot:
            ids[:, W - 1] = S + np.arange(m)
        slot = np.where(np.arange(N) < S, np.arange(N), W - 1).astype(np.int32)
        block = None  # one shared block
        is_target = (np.arange(N) < S) & (nodes >= 0)  # a bucketed width's padding slots are not
    else:
        N = m * W
        nodes = layout.members.reshape(-1)
        ids = np.where(layout.members >= 0, np.arange(N).reshape(m, W), -1).astype(np.int32)
        slot = (np.arange(N) % W).astype(np.int32)
        block = np.arange(N) // W
        is_target = flat_targets(layout)
    end_of = np.full(N, -1)
    if layout.has_depot:
        end_of[ids[:, W - 1]] = np.arange(m)
    ls = slot_ls_arrays(problem, nodes, is_target, block, n_cand, max_route=S, capacity=S, end_of=end_of)
    return ls, ids, slot


def flat_ends(layout) -> np.ndarray:
    """``(m·W,)`` the robot whose depot each flat slot ``k·W + s`` holds, ``-1`` elsewhere."""
    m, W = layout.members.shape
    out = np.full(m * W, -1, dtype=np.int64)
    if layout.has_depot:
        out[np.arange(m) * W + W - 1] = np.arange(m)
    return out


def flat_targets(layout) -> np.ndarray:
    """``(m·W,)`` which flat slots ``k·W + s`` of a layout hold a target (not padding, not a depot)."""
    m, W = layout.members.shape
    is_target = layout.members.reshape(-1) >= 0
    if layout.has_depot:
        is_target[np.arange(m) * W + W - 1] = False
    return is_target
