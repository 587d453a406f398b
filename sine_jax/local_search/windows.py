"""Time-window segments on device: a route's duration and time warp by concatenation.

The algebra of HGS-TW (Vidal et al., 2013; PyVRP's duration segments carry the same ideas): a
segment of consecutive stops is summarised by four numbers — ``duration`` (its least time:
travel, dwell and the waiting it cannot avoid), ``warp`` (its time warp: how far it must travel
back in time to keep every window, 0 when it can), ``early`` and ``late`` (the earliest and the
latest time it can begin without waiting / without warping) — and two segments concatenate in
O(1) (:func:`concat`). So a route's schedule is an associative reduction of its stops
(:func:`route_segments`, ``jax.lax.associative_scan``: prefixes and suffixes of every route, the
forward and backward time slack a move evaluation reads), and a route keeps every window exactly
when its time warp is 0. Waiting is allowed, lateness is not: a window ``[e, l]`` is kept when
service begins in it.

Each stop is folded with the leg that reaches it (:func:`stop_segments`), so the reduction needs no
travel argument; :data:`IDENTITY`-valued entries (``early = −inf``, ``late = +inf``, no
duration) pad routes. Times in float32, the problem's time unit (leg length over speed).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


class Segment(NamedTuple):
    """A segment of stops (arrays broadcast alike): least duration, time warp, and the earliest
    and latest times it can begin (without waiting; without time warp)."""

    duration: jax.Array
    warp: jax.Array
    early: jax.Array
    late: jax.Array


def concat(a: Segment, b: Segment, travel=0.0) -> Segment:
    """``a`` then ``b``, ``travel`` apart (HGS-TW's concatenation; associative for ``travel = 0``,
    with :func:`identity` both sides' neutral element)."""
    delta = a.duration - a.warp + travel
    wait = jnp.maximum(b.early - delta - a.late, 0.0)
    warp = jnp.maximum(a.early + delta - b.late, 0.0)
    return Segment(
        duration=a.duration + b.duration + travel + wait,
        warp=a.warp + b.warp + warp,
        early=jnp.maximum(b.early - delta, a.early) - wait,
        late=jnp.minimum(b.late - delta, a.late) + warp,
    )


def identity(shape=()) -> Segment:
    """The neutral segment: no stop, no time, any start."""
    z = jnp.zeros(shape, jnp.float32)
    return Segment(z, z, jnp.full(shape, -jnp.inf), jnp.full(shape, jnp.inf))


def stop_segments(legs, service, early, late) -> Segment:
    """Stops reached by ``legs`` (time of the leg that arrives, broadcast): the leg then the
    stop's dwell ``service`` in its window ``[early, late]`` — as a segment that begins where
    the leg does."""
    legs = jnp.asarray(legs, jnp.float32)
    return Segment(
        duration=legs + service,
        warp=jnp.zeros_like(legs),
        early=early - legs,
        late=late - legs,
    )


def route_segments(
    routes, cnt, T, service, early, late, end_early, end_late, reverse: bool = False
) -> Segment:
    """Every prefix (``reverse``: suffix) segment of each route, over stops ``(m, P + 1)``.

    Args:
      routes: ``(m, P)`` int32 slot ids in visiting order, the route's start slot first,
        ``-1`` padding after ``cnt`` entries.
      cnt: ``(m,)`` entries in use.
      T: ``(N, N)`` leg times between slots (row → column; a leg into a start slot is the leg to
        its robot's end, as :func:`~sine_jax.problem.problem.slot_distances` has them; dwell
        times not folded in).
      service, early, late: ``(N,)`` each slot's dwell and window (a start slot's: its
        robot's departure window, dwell 0).
      end_early, end_late: ``(m,)`` the window of each route's end (``-inf`` / the end node's
        closing; ``inf`` on an open path).
    Returns:
      a :class:`Segment` of ``(m, P + 1)`` arrays: entry ``j`` the route's first ``j + 1`` stops
      (the last: the whole route, back at its end); ``reverse``: its stops from ``j`` on.
    """
    m, P = routes.shape
    ok = jnp.arange(P)[None, :] < cnt[:, None]
    slot = jnp.maximum(routes, 0)
    prev = jnp.concatenate([slot[:, :1], slot[:, :-1]], axis=1)
    legs = jnp.where(ok & (jnp.arange(P)[None, :] > 0), T[prev, slot], 0.0)
    stops = stop_segments(legs, service[slot], early[slot], late[slot])
    ident = identity((m, P))
    stops = Segment(*(jnp.where(ok, s, i) for s, i in zip(stops, ident)))
    last = slot[jnp.arange(m), jnp.maximum(cnt - 1, 0)]
    back = stop_segments(T[last, slot[:, 0]], 0.0, end_early, end_late)  # the leg to the end
    elems = Segment(*(jnp.concatenate([s, b[:, None]], axis=1) for s, b in zip(stops, back)))
    if reverse:  # the scan runs over the flipped stops: its left operand is the later segment
        return jax.lax.associative_scan(lambda a, b: concat(b, a), elems, reverse=True, axis=1)
    return jax.lax.associative_scan(concat, elems, axis=1)


def route_warp(routes, cnt, T, service, early, late, end_early, end_late) -> tuple[jax.Array, jax.Array]:
    """``(warp, duration)`` ``(m,)`` of each whole route (:func:`route_segments`' last prefix):
    0 warp exactly when it keeps every window."""
    seg = route_segments(routes, cnt, T, service, early, late, end_early, end_late)
    return seg.warp[:, -1], seg.duration[:, -1]


def slot_windows(problem, nodes, folded: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(service, early, late)`` ``(N,)`` float32 of slots standing for ``nodes`` (``-1``
    padding: no dwell, any time): each node's dwell and window, a start slot's its departure
    window (:attr:`~sine_jax.Problem.time_windows`).

    ``folded``: for leg times that hold the dwell times already (``slot_distances`` folds
    ``(s_i + s_j) / 2`` into each leg): no dwell, and each window shifted by ``s / 2`` — a stop
    is reached ``s / 2`` later and left when its service begins, the other half riding on the
    next leg — which gives the same warp and durations."""
    nodes = np.asarray(nodes, dtype=np.int64)
    w = problem.time_windows
    ok = nodes >= 0
    safe = np.maximum(nodes, 0)
    service = np.where(ok, problem.service_times[safe], 0.0)
    shift = service / 2 if folded else 0.0
    early = np.where(ok, w[safe, 0] + shift, -np.inf)
    late = np.where(ok, w[safe, 1] + shift, np.inf)
    service = np.zeros_like(service) if folded else service
    return service.astype(np.float32), early.astype(np.float32), late.astype(np.float32)


def end_windows(problem) -> tuple[np.ndarray, np.ndarray]:
    """``(end_early, end_late)`` ``(m,)`` float32: the window each route must reach its end in
    (any time, and never late, on an open path)."""
    ends = problem.robot_ends
    w = problem.time_windows
    late = np.where(ends < 0, np.inf, w[np.maximum(ends, 0), 1])
    return np.full(problem.n_robots, -np.inf, np.float32), late.astype(np.float32)
