"""The colony's device arrays of a layout (:func:`build_arrays`): distances (a matrix, or
coordinates), candidate lists, log η, the backbone, the seed tours and the reference
lengths."""

from __future__ import annotations

import numpy as np

from .. import _device, _stop
from ..colony.types import ProblemArrays
from ..objectives import device_limit
from ..problem.problem import Problem
from .distances import (
    block_rows,
    nearest_neighbour_length,
    nearest_neighbour_points,
    nearest_slots,
    pair_rows,
    point_distances,
)
from .slots import Layout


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
    d_cand = pair_rows(problem, mem[:, None], mem[cand[:, :n_cand]]) / spd
    d_cand[mem < 0] = 0.0
    has = succ >= 0
    leg = np.zeros(W)
    leg[has] = pair_rows(problem, mem[has], mem[succ[has]]) / spd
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
    seed, seqs = _seed_tours(layout)
    # Candidate lists inside each block, nearest first (real target slots only; padded with
    # the row's own slot, which is always visited): construction samples among the first
    # ``n_cand`` and falls back to the first unvisited of the whole (longer) list.
    K = max(1, min(max(n_cand, FALLBACK_CAND), W - 1)) if n_cand > 0 else 1
    n_cand = min(n_cand, K)  # a block narrower than the lists: every other slot
    cand = np.tile(np.arange(W)[None, :, None], (m, 1, K)).astype(np.int32)
    dist = None if points else np.zeros((m, W, W), dtype=np.float32 if sparse else np.float64)
    d_cand = np.zeros((m, W, n_cand)) if sparse else None  # float64 legs of the candidate entries
    seed_len = np.zeros(m)
    low = np.inf
    for k in range(m):
        seq = seqs[k]
        succ = np.full(W, -1, dtype=np.int64)
        succ[seq] = np.roll(seq, -1)
        if points:
            assert d_cand is not None  # points need candidate lists (sparse)
            cand[k], d_cand[k], leg, lo_k = _point_block(problem, layout, k, K, n_cand, succ)
        else:
            assert dist is not None
            leg, lo_k = _matrix_block(problem, layout, k, succ, dist[k], cand[k], d_cand, n_cand)
        low = min(low, lo_k)
        seed_len[k] = leg[seq].sum() if len(seq) > 1 else 0.0
    tiny = (low if np.isfinite(low) else 1.0) * 1e-3
    cols = cand[..., :n_cand] if sparse else None
    legs = d_cand if sparse else dist
    assert legs is not None
    log_eta = _log_eta(valid, legs, cols, tiny)
    del d_cand
    backbone = _backbone(layout, valid, mst_edges, cols, log_eta.shape)
    nn_len = _nn_lengths(problem, layout, seqs, dist, sparse, points)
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


def _seed_tours(layout: Layout) -> tuple[np.ndarray, list[np.ndarray]]:
    """``(m, W)`` int32 seed tours (the blocks' members in slot order, which is the
    Christofides order; joint: each robot's piece of it; with depots the depot slot first;
    -1 padding) and each one's slots as a list (no distance needed)."""
    m, W = layout.members.shape
    seed = np.full((m, W), -1, dtype=np.int32)
    seqs = []
    if layout.joint:  # robot k's consecutive piece of one seed tour
        assert layout.seed_sizes is not None  # a joint layout has them (slots.build_joint_layout)
        offsets = np.concatenate([[0], np.cumsum(layout.seed_sizes)])
        spans = [range(offsets[k], offsets[k + 1]) for k in range(m)]
    else:
        spans = [range(layout.size[k]) for k in range(m)]
    for k, own in enumerate(spans):
        seq = np.array(([W - 1] if layout.has_depot else []) + list(own), dtype=np.int64)
        seed[k, : len(seq)] = seq
        seqs.append(seq)
    return seed, seqs


def _matrix_block(problem: Problem, layout: Layout, k: int, succ, dist_k, cand_k, d_cand, n_cand: int):
    """Robot ``k``'s block in time units: its legs (the depot slot's column is its end:
    :func:`~sine_jax.problem.problem.slot_distances`) over its speed, row chunk by row chunk,
    written into ``dist_k`` ``(W, W)``, its candidate lists into ``cand_k`` ``(W, K)`` and (sparse:
    ``d_cand`` not None) the candidate legs into ``d_cand[k]``. Returns the seed tour's legs
    ``(W,)`` (``succ``: each slot's successor on it, -1 off it) and the least positive distance."""
    s = int(layout.size[k])
    K = cand_k.shape[-1]
    valid = layout.members[k] >= 0
    leg = np.zeros(layout.width)
    low = np.inf
    for r, D in block_rows(problem, layout, k):
        _stop.check()
        dist_k[r] = D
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
            ok = valid[i]
            cand_k[i[ok], :kk] = nn[ok]
        if d_cand is not None:
            d_cand[k, r] = np.take_along_axis(D, cand_k[r, :n_cand], axis=1)
    return leg, low


def _log_eta(valid: np.ndarray, d: np.ndarray, cols: np.ndarray | None, tiny: float) -> np.ndarray:
    """float32 log η = −log d on the entries between two real slots (0 elsewhere): dense
    ``d (m, W, W)`` (``cols`` None), or sparse ``d (m, W, K)`` on the candidate entries
    ``(k, s, j)`` = edge ``(s, cols[k, s, j])``. Duplicate points (``d = 0``) get the tiny
    positive ``tiny`` so η stays finite."""
    if cols is not None:
        m = valid.shape[0]
        other = np.take_along_axis(valid[:, None, :], cols.reshape(m, 1, -1), 2).reshape(cols.shape)
        both = valid[:, :, None] & other
    else:
        both = valid[:, :, None] & valid[:, None, :]
    return np.where(both, -np.log(np.where(d > 0, d, tiny)), 0.0).astype(np.float32)


def _backbone(layout: Layout, valid: np.ndarray, mst_edges, cols: np.ndarray | None, shape) -> np.ndarray:
    """float32 indicator of the backbone restricted to blocks, ``B_k = T* ∩ (V_k × V_k)``
    (depot edges of robot ``k`` included), of ``shape``: dense on every entry (``cols``
    None), sparse on the candidate entries ``(k, s, j)`` = edge ``(s, cols[k, s, j])``."""
    m = valid.shape[0]
    backbone = np.zeros(shape, dtype=np.float32)
    edges = np.asarray(mst_edges, dtype=np.int64).reshape(-1, 2)
    if cols is not None and edges.size:  # (k, s, j) is on B_k iff (members[k, s], members[k, cand]) ∈ T*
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
    return backbone


def _nn_lengths(problem: Problem, layout: Layout, seqs, dist, sparse: bool, points: bool) -> np.ndarray:
    """``(m,)`` nearest-neighbour reference lengths of the blocks' seed-tour slots (τ0's
    scale, C^nn): from the coordinates (``points``), row by row (sparse) or on the float64
    matrix ``dist`` (dense)."""
    nn_len = np.zeros(layout.members.shape[0])
    for k, sub in enumerate(seqs):
        if points:
            nn_len[k] = nearest_neighbour_points(problem, layout.members[k][sub]) / problem.speed[k]
        elif sparse:

            def row(c, k=k, sub=sub):
                return next(block_rows(problem, layout, k, slice(int(sub[c]), int(sub[c]) + 1)))[1][0, sub]

            nn_len[k] = nearest_neighbour_length(row, size=len(sub))
        else:
            nn_len[k] = nearest_neighbour_length(dist[k][np.ix_(sub, sub)])
    return nn_len
