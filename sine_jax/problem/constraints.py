"""A fleet's constraints on a :class:`~sine_jax.Problem`: dwell times, time windows, payloads,
skills and optional targets with rewards — their validation and the host schedule of a route.

Every field is per node (``(n,)``, the depots' and end nodes' entries 0 / empty, a window's on a
depot its horizon) or per robot (``(m,)``), normalised to tuples so that a problem stays
immutable. Times are in the problem's time unit: a leg of length ``d`` takes ``d / v_k`` for
robot ``k`` (speed 1: the instance's length unit), a target's dwell time adds to its route's
time, and a robot arriving before a window opens waits. A route starts at its start's window
opening (0 without windows) and must be back at its end (its start on closed routes) by the
end's window closing; an open path ends after its last target's service.

This module reads the problem through the attributes of :class:`ProblemView` (it is imported
by :mod:`sine_jax.problem.problem`, so it does not import it back).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

#: The constraint fields of a problem, in the order they are listed and reported.
FIELDS = ("service", "windows", "demands", "capacity", "requires", "skills", "prizes", "required")
#: Relative tolerance of the host checks (a time or load within it of its limit is within it).
RTOL = 1e-9


class ProblemView(Protocol):
    """What this module reads of a :class:`~sine_jax.Problem` (read-only)."""

    @property
    def n_robots(self) -> int: ...
    @property
    def instance(self) -> Any: ...
    @property
    def service(self) -> float | tuple[float, ...] | None: ...
    @property
    def windows(self) -> tuple[tuple[float, float], ...] | None: ...
    @property
    def demands(self) -> float | tuple[float, ...] | None: ...
    @property
    def capacity(self) -> float | tuple[float, ...] | None: ...
    @property
    def requires(self) -> tuple[frozenset, ...] | None: ...
    @property
    def skills(self) -> tuple[frozenset, ...] | None: ...
    @property
    def prizes(self) -> float | tuple[float, ...] | None: ...
    @property
    def required(self) -> bool | tuple[bool, ...] | None: ...
    @property
    def max_length(self) -> float | tuple[float, ...] | None: ...
    @property
    def n(self) -> int: ...
    @property
    def fixed_nodes(self) -> list[int]: ...
    @property
    def targets(self) -> np.ndarray: ...
    @property
    def robot_depots(self) -> np.ndarray | None: ...
    @property
    def robot_ends(self) -> np.ndarray | None: ...
    @property
    def speed(self) -> np.ndarray: ...
    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]: ...


# ---------------------------------------------------------------------------------- fields
def _float64(value, expected: str) -> np.ndarray:
    """``value`` as a float64 array; ``ValueError`` "``expected``, got VALUE" (at most 300
    characters) where it is not one."""
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{expected}, got {value!r}"[:300]) from None


def node_values(value, n: int, fixed: Sequence[int], field: str) -> tuple[float, ...] | None:
    """``None``, or ``(n,)`` finite values ``>= 0`` from a number (every target's value; 0 on
    the fixed nodes) or one value per node (0 on each fixed node). ``ValueError`` naming
    ``field`` and the node otherwise."""
    if value is None:
        return None
    vals = _float64(value, f"{field}: expected a number or one number per node")
    if vals.ndim == 0:
        vals = np.full(n, float(vals))
        vals[list(fixed)] = 0.0
    if vals.shape != (n,):
        raise ValueError(f"{field}: expected a number or one value per node ({n}), got shape {vals.shape}")
    bad = ~np.isfinite(vals) | (vals < 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{field}: node {i} has {float(vals[i])!r}; every value must be finite and >= 0")
    for i in fixed:
        if vals[i] != 0:
            raise ValueError(
                f"{field}: node {i} is a depot or an end, its value must be 0, got {float(vals[i])!r}"
            )
    return tuple(float(v) for v in vals)


def node_windows(value, n: int) -> tuple[tuple[float, float], ...] | None:
    """``None``, or ``(n,)`` pairs ``(early, late)`` with ``early`` finite and ``early <= late``
    (``late`` may be ``inf``: no closing)."""
    if value is None:
        return None
    w = _float64(value, "windows: expected one [early, late] pair per node")
    if w.shape != (n, 2):
        raise ValueError(f"windows: expected one [early, late] pair per node, shape ({n}, 2), got {w.shape}")
    bad = ~np.isfinite(w[:, 0]) | np.isnan(w[:, 1]) | (w[:, 1] < w[:, 0])
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"windows: node {i} has [{float(w[i, 0])!r}, {float(w[i, 1])!r}]; "
            "early must be finite and at most late"
        )
    return tuple((float(a), float(b)) for a, b in w)


def _skill_set(value, field: str) -> frozenset:
    if value is None:
        return frozenset()
    if isinstance(value, str):
        return frozenset([value]) if value else frozenset()
    if not isinstance(value, Iterable):
        raise ValueError(f"{field}: expected a skill name or a set of names, got {value!r}")
    out = frozenset(value)
    if not all(isinstance(s, str) and s for s in out):
        raise ValueError(f"{field}: skill names must be non-empty strings, got {sorted(map(repr, out))}")
    return out


def skill_sets(value, count: int, field: str, what: str) -> tuple[frozenset, ...] | None:
    """``None``, or ``count`` frozensets of skill names from a sequence (one entry per
    ``what``: a name, a set of names or ``None``) or a mapping ``index → entry``."""
    if value is None:
        return None
    if isinstance(value, Mapping):
        out: list[frozenset] = [frozenset()] * count
        for i, v in value.items():
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < count:
                raise ValueError(f"{field}: key {i!r} is no {what} index in [0, {count})")
            out[int(i)] = _skill_set(v, f"{field}[{i}]")
        return tuple(out)
    if isinstance(value, str) or not isinstance(value, Sequence | np.ndarray):
        raise ValueError(f"{field}: expected one entry per {what} ({count}), got {value!r}")
    if len(value) != count:
        raise ValueError(f"{field}: expected one entry per {what} ({count}), got {len(value)}")
    return tuple(_skill_set(v, f"{field}[{i}]") for i, v in enumerate(value))


def node_flags(value, n: int, fixed: Sequence[int]) -> tuple[bool, ...] | None:
    """``required``: ``None`` or ``True`` (every target must be visited: stored as ``None``),
    ``False`` (every target optional), or one bool per node (fixed nodes count as required)."""
    if value is None or value is True:
        return None
    if value is False:
        flags = np.zeros(n, dtype=bool)
    else:
        vals = (
            list(value) if isinstance(value, Sequence | np.ndarray) and not isinstance(value, str) else None
        )
        if vals is None or len(vals) != n or not all(isinstance(v, bool | np.bool_) for v in vals):
            raise ValueError(
                f"required: expected True, False or one bool per node ({n}), got {value!r}"[:300]
            )
        flags = np.array(vals, dtype=bool)
    flags[list(fixed)] = True
    return None if flags.all() else tuple(bool(v) for v in flags)


# ---------------------------------------------------------------------------------- derived
def in_use(p: ProblemView) -> tuple[str, ...]:
    """The constraint fields ``p`` sets, in :data:`FIELDS` order."""
    return tuple(f for f in FIELDS if getattr(p, f) is not None)


def allowed(p: ProblemView) -> np.ndarray:
    """``(m, n)`` bool: robot ``k`` may visit node ``i`` (``i``'s required skills are among
    ``k``'s); all true without ``requires``."""
    m, n = p.n_robots, p.n
    if p.requires is None:
        return np.ones((m, n), dtype=bool)
    have = p.skills or (frozenset(),) * m
    return np.array([[need <= have[k] for need in p.requires] for k in range(m)], dtype=bool)


def assignable(ok: np.ndarray, lo, hi, must=None) -> bool:
    """Whether some assignment of targets to robots keeps eligibility (``ok``: ``(m, n_t)``
    bool, robot ``k`` may visit target ``j``) and the size bounds ``lo ≤ s ≤ hi``, holding the
    targets of ``must`` (``(n_t,)`` bool, default all; the others may be left out). A feasible
    flow with lower bounds (source → groups of targets with one eligibility → robots → sink),
    decided by one maximum flow (Edmonds–Karp over the groups: small; no scipy in this layer)."""
    ok = np.asarray(ok, dtype=bool)
    m, n_t = ok.shape
    must = np.ones(n_t, dtype=bool) if must is None else np.asarray(must, dtype=bool)
    keys, count = np.unique(np.vstack([ok, must[None, :]]).T, axis=0, return_counts=True)
    G, big = len(keys), n_t + 1
    src, snk, s2, t2 = 0, 1, G + m + 2, G + m + 3  # the flow's ends, then the lower bounds' ends
    cap: dict[int, dict[int, int]] = {v: {} for v in range(G + m + 4)}
    excess = np.zeros(G + m + 4, dtype=np.int64)

    def edge(u: int, v: int, low: int, high: int) -> None:
        cap[u][v] = cap[u].get(v, 0) + high - low
        cap[v].setdefault(u, 0)
        excess[v] += low
        excess[u] -= low

    for g in range(G):
        edge(src, 2 + g, int(count[g]) if keys[g, m] else 0, int(count[g]))
        for j in np.flatnonzero(keys[g, :m]).tolist():
            edge(2 + g, 2 + G + j, 0, int(count[g]))
    for k in range(m):
        edge(2 + G + k, snk, int(lo[k]), int(hi[k]))
    edge(snk, src, 0, big)
    for v in np.flatnonzero(excess):
        edge(s2, int(v), 0, int(excess[v])) if excess[v] > 0 else edge(int(v), t2, 0, int(-excess[v]))
    return _max_flow(cap, s2, t2) == int(excess[excess > 0].sum())


def _max_flow(cap: dict[int, dict[int, int]], s: int, t: int) -> int:
    """The maximum flow from ``s`` to ``t`` of residual capacities ``cap`` (changed in place)."""
    flow = 0
    while True:
        parent: dict[int, int] = {s: s}
        queue = deque([s])
        while queue and t not in parent:
            u = queue.popleft()
            for v, c in cap[u].items():
                if c > 0 and v not in parent:
                    parent[v] = u
                    queue.append(v)
        if t not in parent:
            return flow
        path, v = [], t
        while v != s:
            path.append((parent[v], v))
            v = parent[v]
        b = min(cap[u][v] for u, v in path)
        for u, v in path:
            cap[u][v] -= b
            cap[v][u] += b
        flow += b


def check_assignment(p: ProblemView) -> None:
    """With ``requires``: refuse a problem whose skills and size bounds leave no assignment of
    the targets to robots that may visit them, each robot within its bounds (``ValueError``
    naming ``requires`` and, where one robot alone is short of targets, the robot)."""
    if p.requires is None:
        return
    lo, hi = p.bounds
    ok = allowed(p)[:, p.targets]
    few = ok.sum(axis=1) < lo
    if few.any():
        k = int(np.argmax(few))
        have = sorted(p.skills[k]) if p.skills is not None else []
        raise ValueError(
            f"requires: robot {k} (skills {have}) may visit {int(ok[k].sum())} targets, fewer than its "
            f"{int(lo[k])} min_targets"
        )
    if not assignable(ok, lo, hi, must=required_mask(p)[p.targets]):
        raise ValueError(
            f"requires: no assignment of the targets to robots with their skills keeps every robot "
            f"within its size bounds (min_targets {lo.tolist()}, max_targets {hi.tolist()})"
        )


def windows_array(p: ProblemView) -> np.ndarray:
    """``(n, 2)`` float64 windows ``[early, late]`` (``[0, inf]`` without them)."""
    if p.windows is None:
        return np.tile([0.0, np.inf], (p.n, 1))
    return np.asarray(p.windows, dtype=np.float64)


def _array(values, n: int, fill: float = 0.0) -> np.ndarray:
    return np.full(n, fill) if values is None else np.asarray(values, dtype=np.float64)


def service_array(p: ProblemView) -> np.ndarray:
    """``(n,)`` float64 dwell times (0 without them)."""
    return _array(p.service, p.n)


def demand_array(p: ProblemView) -> np.ndarray:
    """``(n,)`` float64 demands (0 without them)."""
    return _array(p.demands, p.n)


def capacity_array(p: ProblemView) -> np.ndarray:
    """``(m,)`` float64 capacities (``inf`` without them)."""
    return _array(p.capacity, p.n_robots, np.inf)


def prize_array(p: ProblemView) -> np.ndarray:
    """``(n,)`` float64 rewards (0 without them)."""
    return _array(p.prizes, p.n)


def uniform_demand(p: ProblemView) -> float | None:
    """The one demand every target has (``None`` without demands, or when they differ)."""
    if p.demands is None:
        return None
    q = demand_array(p)[p.targets]
    return float(q[0]) if q.size and np.all(q == q[0]) else None


def count_limit(p: ProblemView) -> np.ndarray | None:
    """``(m,)`` int64 most targets each robot can carry when every target has one demand
    ``q > 0``: ``⌊capacity_k / q⌋`` (relative tolerance :data:`RTOL`; a robot without a
    capacity: every target); ``None`` otherwise. A payload of one demand is then a size bound."""
    q = uniform_demand(p)
    if not q:
        return None
    n_t = len(p.targets)
    cap = capacity_array(p)
    return np.where(np.isfinite(cap), np.floor(cap / q * (1 + RTOL)), n_t).astype(np.int64)


def general_payload(p: ProblemView) -> bool:
    """Whether ``p``'s payload is more than a size bound: demands that differ between targets
    (one demand each is :func:`count_limit`'s size bound; no demand at all, no payload)."""
    return p.demands is not None and count_limit(p) is None and bool(demand_array(p).any())


def required_mask(p: ProblemView) -> np.ndarray:
    """``(n,)`` bool: the node must be visited (every target without ``required``)."""
    return np.ones(p.n, dtype=bool) if p.required is None else np.asarray(p.required, dtype=bool)


# ---------------------------------------------------------------------------------- checks
def check(p: ProblemView, mode: str) -> None:
    """Refuse constraints no solution can meet, or that cannot mean anything: ``ValueError``
    naming the field and the target (or robot) at fault."""
    if (p.demands is None) != (p.capacity is None):
        have, need = ("demands", "capacity") if p.capacity is None else ("capacity", "demands")
        raise ValueError(
            f"{have}: given without {need}; payloads need both (demands per node, capacity per robot)"
        )
    if p.prizes is not None and p.required is None:
        raise ValueError(
            "prizes: every target is required, so no reward changes a plan; mark the optional "
            "targets with required=False (or one flag per node)"
        )
    if p.windows is not None and mode == "free":
        raise ValueError(
            "windows: need depots (a route starts at its depot's window opening); free cycles have none"
        )
    ok = allowed(p)[:, p.targets]  # (m, n_t)
    _check_skills(p, ok)
    if p.demands is not None:
        _check_demands(p, ok)
    if p.windows is not None:
        _check_windows(p, ok)


def _check_skills(p: ProblemView, ok: np.ndarray) -> None:
    none = ~ok.any(axis=0)
    if none.any():
        t = int(p.targets[int(np.argmax(none))])
        assert p.requires is not None  # without requires every robot may visit every target
        have = [sorted(s) for s in (p.skills or (frozenset(),) * p.n_robots)]
        raise ValueError(
            f"requires: target {t} needs the skills {sorted(p.requires[t])}, which no robot has "
            f"together (the robots' skills: {have}); no robot may visit it"
        )


def _check_demands(p: ProblemView, ok: np.ndarray) -> None:
    q, cap, t = demand_array(p), capacity_array(p), p.targets
    fits = ok & (q[t][None, :] <= cap[:, None] * (1 + RTOL))
    if not fits.any(axis=0).all():
        j = int(np.argmin(fits.any(axis=0)))
        top = float(cap[ok[:, j]].max())
        raise ValueError(
            f"demands: target {int(t[j])} has demand {q[t[j]]:.6g}, above the capacity of every robot "
            f"that may visit it (the largest {top:.6g})"
        )
    need = float(q[t][required_mask(p)[t]].sum())
    if need > cap.sum() * (1 + RTOL):
        raise ValueError(
            f"demands: the required targets' demands sum to {need:.6g}, more than the fleet's capacity "
            f"{float(cap.sum()):.6g}"
        )
    least = np.where(ok, q[t][None, :], np.inf).min(axis=1)  # (m,) the lightest target each may take
    if np.any(least > cap * (1 + RTOL)):
        k = int(np.argmax(least > cap * (1 + RTOL)))
        raise ValueError(
            f"capacity: robot {k} has capacity {cap[k]:.6g}, below the demand of every target it may "
            f"visit (the least {least[k]:.6g}); every robot visits at least one target"
        )
    carry = count_limit(p)
    n_req = int(required_mask(p)[t].sum())
    if carry is not None and carry.sum() < n_req:
        raise ValueError(
            f"demands: every target has demand {q[t[0]]:.6g}, so the robots carry {int(carry.sum())} "
            f"targets in all (⌊capacity / demand⌋ each), fewer than the {n_req} required"
        )


def _check_windows(p: ProblemView, ok: np.ndarray) -> None:
    """Each target reachable in its window by some robot allowed there, directly from its
    start, with time to reach its end before the end's window closes."""
    w, s, t = windows_array(p), service_array(p), p.targets
    starts, ends, v = p.robot_depots, p.robot_ends, p.speed
    assert starts is not None and ends is not None
    arrive = w[starts, 0][None, :] + p.instance.pair(starts[None, :], t[:, None]) / v[None, :]  # (n_t, m)
    done = np.maximum(arrive, w[t, 0][:, None]) + s[t][:, None]
    back = p.instance.pair(t[:, None], np.maximum(ends, 0)[None, :]) / v[None, :]
    home = np.where(ends[None, :] < 0, -np.inf, done + back - w[np.maximum(ends, 0), 1][None, :])
    tol = RTOL * np.maximum(1.0, np.abs(w[t, 1]))[:, None]
    fine = ok.T & (arrive <= w[t, 1][:, None] + tol) & (home <= tol)
    if not fine.any(axis=1).all():
        j = int(np.argmin(fine.any(axis=1)))
        i = int(t[j])
        k = int(np.argmin(np.where(ok[:, j], arrive[j], np.inf)))
        why = (
            f"the earliest arrival, robot {k}'s directly from its start, is {arrive[j, k]:.6g}"
            if arrive[j, k] > w[i, 1] + tol[j, 0]
            else f"robot {k} reaches it at {arrive[j, k]:.6g} but cannot be back at its end in time"
        )
        raise ValueError(f"windows: target {i}'s window [{w[i, 0]:.6g}, {w[i, 1]:.6g}] cannot be met: {why}")


# ---------------------------------------------------------------------------------- schedule
@dataclass(frozen=True)
class Schedule:
    """One robot's timeline along its route (times in the problem's time unit).

    Attributes:
      arrival: ``(r,)`` arrival time at each target.
      begin: ``(r,)`` start of service at each target (the arrival, or the window's opening).
      finish: when the route ends: arrival at its end (after the last target's service on an
        open path).
      start: when it leaves its start (the start's window opening; 0 without windows).
      travel, service, waiting: the route's time driving, dwelling at targets and waiting for
        windows to open; ``finish - start`` is their sum.
      late: ``(r + 1,)`` how far each arrival (and the last, at the end) is past its window's
        closing (0 within it).
    """

    arrival: np.ndarray
    begin: np.ndarray
    start: float
    finish: float
    travel: float
    service: float
    waiting: float
    late: np.ndarray

    @property
    def duration(self) -> float:
        return self.finish - self.start


def schedule(p: ProblemView, k: int, route: np.ndarray, nodes: np.ndarray) -> Schedule:
    """Robot ``k``'s :class:`Schedule` along ``route`` (its targets), ``nodes`` being every node
    it passes (:meth:`~sine_jax.Problem.route_nodes`)."""
    w, s, v = windows_array(p), service_array(p), float(p.speed[k])
    legs = p.instance.pair(nodes[:-1], nodes[1:]) / v
    r = np.asarray(route, dtype=np.int64)
    free = p.robot_depots is None
    t = start = 0.0 if free else float(w[nodes[0], 0])
    arrival, begin = np.empty(r.size), np.empty(r.size)
    for j, i in enumerate(r.tolist()):
        t += 0.0 if (free and j == 0) else float(legs[j - free])
        arrival[j] = t
        t = begin[j] = max(t, float(w[i, 0]))
        t += float(s[i])
    end_legs = legs[r.size - free :]  # the leg to the end (a free cycle: back to its first target)
    t += float(end_legs.sum())
    late = np.maximum(np.append(arrival - w[r, 1], t - w[nodes[-1], 1] if end_legs.size else 0.0), 0.0)
    return Schedule(
        arrival=arrival,
        begin=begin,
        start=start,
        finish=t,
        travel=float(legs.sum()),
        service=float(s[r].sum()),
        waiting=float((begin - arrival).sum()),
        late=late,
    )


# ---------------------------------------------------------------------------------- solvers
#: The constraint fields an algorithm may search under by itself (``handles`` of
#: :func:`unsupported`): sine+ keeps skills in its partition, moves and kicks.
SKILL_FIELDS = ("requires", "skills")
#: … and payloads (demands and capacities) in its partition, moves and kicks.
PAYLOAD_FIELDS = ("demands", "capacity")
#: … and optional targets with rewards in its local search (drop and insert moves).
PRIZE_FIELDS = ("prizes", "required")


def unsupported(p: ProblemView, algorithm: str, handles: Sequence[str] = ()) -> dict[str, str]:
    """The constraint fields of ``p`` that ``algorithm``'s search cannot handle yet, each with
    why (but those it ``handles`` itself, e.g. :data:`SKILL_FIELDS`). Dwell times are folded
    into the legs (:func:`~sine_jax.problem.problem.slot_distances`), which every algorithm
    reads, exactly when every robot has one speed and no range (a range
    limits length, not time); demands when every target has the same one (then a capacity is a
    size bound, :meth:`~sine_jax.Problem.bounds`, which every algorithm keeps); the other fields
    are not searched under yet (the evaluation scores and checks them all)."""
    out = {f: "" for f in in_use(p) if f not in handles}
    if "demands" in out and (count_limit(p) is not None or not demand_array(p).any()):
        del out["demands"], out["capacity"]  # one demand each (a size bound: Problem.bounds), or none
    if "service" in out:
        if p.max_length is not None:
            out["service"] = " with max_length (the range limits length, the folded legs hold time)"
        elif len(set(p.speed.tolist())) > 1:
            out["service"] = " with robots of different speeds (the legs hold one speed's dwell)"
        else:
            del out["service"]
    return out


def refuse_unsupported(p: ProblemView, algorithm: str, handles: Sequence[str] = ()) -> None:
    """``ValueError`` naming the first constraint field of ``p`` that ``algorithm`` cannot
    search under yet (:func:`unsupported`; ``handles``: the fields it searches under itself),
    so that no solver ignores one silently."""
    left = unsupported(p, algorithm, handles)
    if left:
        field, why = next(iter(left.items()))
        raise ValueError(
            f"{field}: not supported by algorithm {algorithm!r}{why} yet (the problem sets "
            f"{', '.join(in_use(p))}); sj.evaluate scores and checks routes under them"
        )
