"""The multi-robot problem: an instance, a team size, depots, per-robot size bounds, and a
fleet's constraints (:mod:`sine_jax.problem.constraints`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from . import constraints as _con
from .instance import Instance

MODES = ("free", "shared", "per_robot")
#: Where a robot's route ends: back at its start, anywhere (an open path: the route ends at its
#: last target), or at a given node.
END_KINDS = ("start", "open")
#: ``Problem.robot_ends`` entry of a robot whose route is an open path.
OPEN = -1


def _whole(v) -> bool:
    """Whether ``v`` is a whole number within int64 (not a bool, a string, NaN or ±inf)."""
    try:
        return not isinstance(v, (bool, np.bool_, str, bytes)) and int(v) == v and abs(int(v)) < 2**63
    except (TypeError, ValueError, OverflowError):
        return False


def _as_bounds(value, m: int, field: str) -> tuple[int, ...] | None:
    if value is None:
        return None
    if np.isscalar(value):
        if not _whole(value):
            raise ValueError(f"{field}: must be an integer, got {value!r}")
        return (int(cast(int, value)),) * m
    try:
        vals = tuple(value)
    except TypeError:
        raise ValueError(f"{field}: must be an integer or one per robot, got {value!r}") from None
    if len(vals) != m:
        raise ValueError(f"{field}: expected one value per robot ({m}), got {len(vals)}: {list(vals)}")
    for v in vals:
        if not _whole(v):
            raise ValueError(f"{field}: must hold integers, got {v!r}")
    return tuple(int(v) for v in vals)


def _as_positive(value, m: int, field: str, allow_inf: bool) -> tuple[float, ...] | None:
    """``None``, or one positive float per robot from a scalar or a length-``m`` sequence."""
    if value is None:
        return None
    try:
        vals = np.asarray(value, dtype=np.float64)
        if vals.ndim == 0:
            vals = np.full(m, float(vals))
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a number or one number per robot, got {value!r}") from None
    if vals.shape != (m,):
        raise ValueError(f"{field}: expected one value per robot ({m}), got {list(np.ravel(vals))}")
    bad = ~(vals > 0) | (np.isinf(vals) & (not allow_inf)) | np.isnan(vals)
    if np.any(bad):
        k = int(np.argmax(bad))
        what = "positive" if allow_inf else "positive and finite"
        raise ValueError(f"{field}: robot {k} has {float(vals[k])!r}; every value must be {what}")
    return tuple(float(v) for v in vals)


def _as_node(value, field: str, labels: Sequence[str] | None = None) -> int:
    """An integral node id, or a node label (a ``str``) looked up in ``labels`` (the instance's
    ``meta["labels"]``); ``True`` / ``2.5`` / an unknown or repeated label raise ``ValueError``
    naming ``field``."""
    if isinstance(value, str):
        if not labels:
            raise ValueError(f"{field}: {value!r} is a label, but the instance has no node labels")
        hits = [i for i, lab in enumerate(labels) if str(lab) == value]
        if len(hits) != 1:
            why = "no node has" if not hits else f"{len(hits)} nodes ({hits[:5]}) have"
            raise ValueError(f"{field}: {why} the label {value!r}")
        return hits[0]
    if not _whole(value):
        raise ValueError(f"{field}: must be an int or a sequence of ints, got {value!r}")
    return int(value)


@dataclass(frozen=True, eq=False)
class Problem:
    """An :class:`Instance` plus ``n_robots``, depots and optional size bounds. Immutable.

    Args:
      instance: the nodes and distances.
      n_robots: team size ``m >= 1``.
      depots: ``None`` — free cycles, every node is a target; an ``int`` — one shared depot
        where every tour starts and ends; a sequence of ``m`` ints — robot ``k`` starts and
        ends at ``depots[k]`` (several robots may share one). Targets are the non-depot nodes.
        A ``str`` in place of an int is a node label (``instance.meta["labels"]``, as read
        from a CSV); it is stored as the node id.
      min_targets, max_targets: per-robot bounds on the number of targets (an int for all
        robots or one per robot). Every robot visits at least one target, so the lower bound
        defaults to 1 and the upper to the number of targets.
      ends: where each route ends (needs depots): ``"start"`` (default: back at its start),
        ``"open"`` (an open path, ending at its last target), or one entry per robot, each
        ``"start"``, ``"open"`` or a node (id or label). A node where a robot ends is not a
        target (like a start).
      speeds: per-robot speeds ``v_k > 0`` (a number for all or one per robot; default 1).
        ``J`` is then in time: ``λ·Σ L_k/v_k + (1−λ)·max_k L_k/v_k``.
      max_length: per-robot maximum route length (a hard limit, in the instance's length
        units; ``inf`` = none). A problem no solution can meet, because some target is out
        of every robot's reach, is refused.
      service: dwell time at each target (a number for every target, or one per node, 0 on
        depots and ends), in time units (length over speed): it adds to the route's time.
      windows: one ``[early, late]`` pair per node (needs depots): service at a target begins
        in its window (a robot arriving early waits; arriving late is infeasible); a start's
        window is its robot's horizon (it leaves at ``early`` and is back by ``late``), an end
        node's the time its robot must be there by. ``late`` may be ``inf``.
      demands, capacity: payload — a demand per target (a number for all, or one per node, 0
        on depots and ends) and a capacity per robot (a number for all, or one per robot;
        ``inf`` = none): a route's demands sum to at most its robot's capacity. Both or neither.
      requires, skills: the skills each node needs (one entry per node, or a mapping node →
        entry; an entry is a name, a set of names or ``None``) and those each robot has (one
        entry per robot): robot ``k`` may visit target ``i`` only when ``requires[i] ⊆
        skills[k]``.
      prizes, required: a reward per target (a number for all, or one per node) and which
        targets must be visited (``True``, the default; ``False``: every target is optional;
        or one bool per node). An optional target may be skipped; ``J`` gains ``−Σ`` of the
        rewards of the targets visited, in ``J``'s units (time).
    A target no robot may visit (skills), carry (a demand above every capacity) or reach in its
    window is refused with a ``ValueError`` naming the field, as is a reward when every target
    is required (:func:`sine_jax.problem.constraints.check`).

    Attributes:
      constraints: the constraint fields this problem sets, in
        :data:`~sine_jax.problem.constraints.FIELDS` order (``()`` for a plain problem).
      service_times: ``(n,)`` float64 dwell times (0 without ``service``).
      time_windows: ``(n, 2)`` float64 ``[early, late]`` (``[0, inf]`` without ``windows``).
      demand, capacities: ``(n,)`` float64 demands (0 without ``demands``) and ``(m,)``
        capacities (``inf`` without ``capacity``).
      allowed: ``(m, n)`` bool: robot ``k`` may visit node ``i`` (its skills cover ``requires[i]``).
      prize, required_mask: ``(n,)`` float64 rewards (0 without ``prizes``) and ``(n,)`` bool,
        the node must be visited (every node without ``required``).
    """

    instance: Instance
    n_robots: int
    depots: int | tuple[int, ...] | None = None
    min_targets: int | tuple[int, ...] | None = None
    max_targets: int | tuple[int, ...] | None = None
    ends: str | tuple = "start"
    speeds: float | tuple[float, ...] | None = None
    max_length: float | tuple[float, ...] | None = None
    service: float | tuple[float, ...] | None = None
    windows: tuple[tuple[float, float], ...] | None = None
    demands: float | tuple[float, ...] | None = None
    capacity: float | tuple[float, ...] | None = None
    requires: tuple[frozenset, ...] | None = None
    skills: tuple[frozenset, ...] | None = None
    prizes: float | tuple[float, ...] | None = None
    required: bool | tuple[bool, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.instance, Instance):
            raise ValueError(f"instance: expected an Instance, got {type(self.instance).__name__}")
        m = self.n_robots
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)):
            raise ValueError(f"n_robots: must be an integer, got {m!r}")
        m = int(m)
        object.__setattr__(self, "n_robots", m)
        n = self.instance.n
        if m < 1:
            raise ValueError(f"n_robots: must be >= 1, got {m}")
        dep = self.depots
        labels = self.instance.meta.get("labels")
        if dep is not None and not isinstance(dep, str) and np.ndim(dep) > 0:
            dep = tuple(_as_node(d, "depots", labels) for d in cast(Sequence, dep))
            if len(dep) != m:
                raise ValueError(f"depots: expected {m} depots (one per robot), got {len(dep)}: {list(dep)}")
        elif dep is not None:
            dep = _as_node(dep, "depots", labels)
        for d in self.depot_list(dep):
            if not 0 <= d < n:
                raise ValueError(f"depots: node {d} out of range [0, {n})")
        object.__setattr__(self, "depots", dep)
        object.__setattr__(self, "ends", self._check_ends(self.ends, dep, m, n, labels))
        object.__setattr__(self, "speeds", _as_positive(self.speeds, m, "speeds", allow_inf=False))
        object.__setattr__(self, "max_length", _as_positive(self.max_length, m, "max_length", allow_inf=True))
        self._set_constraints()
        n_t = n - len(self.fixed_nodes)
        if m > n_t:
            raise ValueError(f"n_robots: {m} robots but only {n_t} targets")
        lo = _as_bounds(self.min_targets, m, "min_targets")
        hi = _as_bounds(self.max_targets, m, "max_targets")
        object.__setattr__(self, "min_targets", lo)
        object.__setattr__(self, "max_targets", hi)
        _con.check(self, self.mode)
        lo_a, hi_a = self.bounds
        if np.any(lo_a < 1):
            raise ValueError(f"min_targets: every robot visits at least 1 target, got {list(lo_a)}")
        if np.any(hi_a < lo_a):
            k = int(np.argmax(hi_a < lo_a))
            raise ValueError(f"max_targets: robot {k} has max_targets {hi_a[k]} < min_targets {lo_a[k]}")
        if lo_a.sum() > n_t:
            raise ValueError(f"min_targets: bounds sum to {int(lo_a.sum())}, more than the {n_t} targets")
        n_req = int(self.required_mask[self.targets].sum())
        if hi_a.sum() < n_req:
            what = "targets" if n_req == n_t else "required targets"
            raise ValueError(f"max_targets: bounds sum to {int(hi_a.sum())}, fewer than the {n_req} {what}")
        _con.check_assignment(self)
        if self.max_length is not None:
            self._check_reach()

    def _set_constraints(self) -> None:
        """Normalise the constraint fields (:mod:`~sine_jax.problem.constraints`) to tuples."""
        n, m, fixed = self.instance.n, self.n_robots, self.fixed_nodes
        for name in ("service", "demands", "prizes"):
            object.__setattr__(self, name, _con.node_values(getattr(self, name), n, fixed, name))
        object.__setattr__(self, "windows", _con.node_windows(self.windows, n))
        object.__setattr__(self, "capacity", _as_positive(self.capacity, m, "capacity", allow_inf=True))
        req = _con.skill_sets(self.requires, n, "requires", "node")
        if req is not None:
            for i in fixed:
                if req[i]:
                    raise ValueError(
                        f"requires: node {i} is a depot or an end and needs no skills, got {sorted(req[i])}"
                    )
        object.__setattr__(self, "requires", req if req is None or any(req) else None)
        object.__setattr__(self, "skills", _con.skill_sets(self.skills, m, "skills", "robot"))
        object.__setattr__(self, "required", _con.node_flags(self.required, n, fixed))

    @staticmethod
    def _check_ends(ends, dep, m: int, n: int, labels) -> str | tuple:
        """``"start"`` / ``"open"``, or a tuple of ``m`` entries (``"start"``, ``"open"`` or a
        node id); ``ValueError`` naming ``ends`` otherwise."""
        if isinstance(ends, str) and ends in END_KINDS:
            out: str | tuple = ends
        elif isinstance(ends, str) or np.ndim(ends) == 0:
            raise ValueError(f"ends: expected 'start', 'open' or one entry per robot, got {ends!r}")
        else:
            vals = list(ends)
            if len(vals) != m:
                raise ValueError(f"ends: expected {m} entries (one per robot), got {len(vals)}: {vals}")
            out = tuple(
                v if isinstance(v, str) and v in END_KINDS else _as_node(v, f"ends[{k}]", labels)
                for k, v in enumerate(vals)
            )
            for k, v in enumerate(out):
                if not isinstance(v, str) and not 0 <= v < n:
                    raise ValueError(f"ends[{k}]: node {v} out of range [0, {n})")
            if all(v == "start" for v in out):
                out = "start"
            elif all(v == "open" for v in out):
                out = "open"
        if out != "start" and dep is None:
            raise ValueError(
                f"ends: {ends!r} needs a start per robot (depots=...); free cycles have no start or end"
            )
        return out

    def _check_reach(self) -> None:
        """Refuse a range no solution can meet: a target no robot reaches within its
        ``max_length`` (start → target [→ end], the shortest route through it)."""
        t = self.targets
        starts, ends = self.robot_depots, self.robot_ends
        if starts is None or ends is None:  # free cycles: a target alone is a cycle of length 0
            return
        lim = np.asarray(self.max_length)
        out = self.instance.pair(starts[None, :], t[:, None])  # (n_t, m)
        back = self.instance.pair(t[:, None], np.maximum(ends, 0)[None, :])
        need = out + np.where(ends[None, :] == OPEN, 0.0, back)
        ok = need <= lim[None, :] * (1 + 1e-9)
        if not ok.any(axis=1).all():
            i = int(np.argmin(ok.any(axis=1)))
            k = int(np.argmin(need[i] / lim))
            raise ValueError(
                f"max_length: target {int(t[i])} is out of every robot's range (the nearest, robot {k}, "
                f"needs {need[i, k]:.6g} against max_length {lim[k]:.6g}); no solution can visit it"
            )

    # ------------------------------------------------------------------ derived views
    @staticmethod
    def depot_list(depots) -> list[int]:
        if depots is None:
            return []
        if np.ndim(depots) == 0:
            return [int(depots)]
        return [int(d) for d in depots]

    @classmethod
    def balanced(cls, instance: Instance, n_robots: int, depots=None) -> Problem:
        """The paper's setting: every robot gets ``⌊n_t/m⌋`` or ``⌈n_t/m⌉`` targets."""
        n_t = instance.n - len(set(cls.depot_list(depots)))
        if isinstance(n_robots, (int, np.integer)) and n_robots >= 1:
            return cls(
                instance, n_robots, depots, min_targets=n_t // n_robots, max_targets=-(-n_t // n_robots)
            )
        return cls(instance, n_robots, depots)

    @property
    def mode(self) -> str:
        """``"free"`` (no depot), ``"shared"`` (one depot) or ``"per_robot"``."""
        if self.depots is None:
            return "free"
        return "shared" if np.isscalar(self.depots) else "per_robot"

    @property
    def robot_ends(self) -> np.ndarray | None:
        """``(m,)`` node where each robot's route ends (its start for ``"start"``, :data:`OPEN`
        for an open path), or ``None`` for free cycles."""
        dep = self.robot_depots
        if dep is None:
            return None
        if self.ends == "start":
            return dep
        if self.ends == "open":
            return np.full(self.n_robots, OPEN, dtype=np.int64)
        return np.array(
            [dep[k] if e == "start" else OPEN if e == "open" else int(e) for k, e in enumerate(self.ends)],
            dtype=np.int64,
        )

    @property
    def closed(self) -> bool:
        """Every route returns to its start (free cycles close on themselves)."""
        return self.ends == "start"

    @property
    def fixed_nodes(self) -> list[int]:
        """Sorted nodes that are no target: the depots and the nodes where robots end."""
        out = set(self.depot_list(self.depots))
        if isinstance(self.ends, tuple):
            out |= {int(e) for e in self.ends if not isinstance(e, str)}
        return sorted(out)

    @property
    def speed(self) -> np.ndarray:
        """``(m,)`` float64 robot speeds (1 when none are given)."""
        return np.asarray(self.speeds if self.speeds is not None else (1.0,) * self.n_robots)

    @property
    def length_limit(self) -> np.ndarray:
        """``(m,)`` float64 maximum route lengths (``inf`` when none are given)."""
        return np.asarray(self.max_length if self.max_length is not None else (np.inf,) * self.n_robots)

    # The constraint fields as arrays (the class docstring's Attributes; problem/constraints.py).
    constraints = property(_con.in_use)
    service_times = property(_con.service_array)
    time_windows = property(_con.windows_array)
    demand = property(_con.demand_array)
    capacities = property(_con.capacity_array)
    allowed = property(_con.allowed)
    prize = property(_con.prize_array)
    required_mask = property(_con.required_mask)

    def route_nodes(self, k: int, route) -> np.ndarray:
        """Every node robot ``k`` passes along ``route`` (its targets), in order: start,
        targets and end (the start again on closed routes, nothing more on open paths); a
        free cycle repeats its first target."""
        r = np.asarray(route, dtype=np.int64).reshape(-1)
        dep, ends = self.robot_depots, self.robot_ends
        if dep is None or ends is None:
            return np.concatenate([r, r[:1]])
        e = int(ends[k])
        return np.concatenate([np.array([dep[k]]), r, np.array([] if e == OPEN else [e], dtype=np.int64)])

    @property
    def n(self) -> int:
        """Number of nodes (targets and depots)."""
        return self.instance.n

    @property
    def robot_depots(self) -> np.ndarray | None:
        """``(m,)`` depot node of each robot, or ``None`` for free cycles."""
        if self.depots is None:
            return None
        if self.mode == "shared":
            return np.full(self.n_robots, int(cast(int, self.depots)), dtype=np.int64)
        return np.asarray(self.depots, dtype=np.int64)

    @property
    def targets(self) -> np.ndarray:
        """Sorted ``(n_targets,)`` node ids that must be visited."""
        mask = np.ones(self.n, dtype=bool)
        mask[self.fixed_nodes] = False
        return np.flatnonzero(mask)

    @property
    def n_targets(self) -> int:
        return int(self.n - len(self.fixed_nodes))

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)``: per-robot min and max target counts as ``(m,)`` int arrays — ``hi``
        also within what each robot can carry when every target has one demand ``q``
        (``⌊capacity_k / q⌋``: :func:`~sine_jax.problem.constraints.count_limit`), so that every
        solver keeps such a payload as it keeps size bounds."""
        m, n_t = self.n_robots, self.n_targets
        lo = np.asarray(self.min_targets if self.min_targets is not None else (1,) * m, dtype=np.int64)
        hi = np.asarray(self.max_targets if self.max_targets is not None else (n_t,) * m, dtype=np.int64)
        carry = _con.count_limit(self)
        if carry is not None:
            hi = np.minimum(hi, carry)
        return lo, np.minimum(hi, n_t)

    @property
    def has_bounds(self) -> bool:
        return self.min_targets is not None or self.max_targets is not None

    def replace(self, **changes) -> Problem:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def __repr__(self) -> str:
        extra = ""
        if self.has_bounds:
            lo, hi = self.bounds
            extra = f", targets per robot {int(lo.min())}..{int(hi.max())}"
        if self.ends != "start":
            extra += f", ends {self.ends if isinstance(self.ends, str) else list(self.ends)}"
        if self.speeds is not None:
            extra += f", speeds {self.speed.tolist()}"
        if self.max_length is not None:
            extra += f", max_length {self.length_limit.tolist()}"
        if self.constraints:
            extra += f", constraints {list(self.constraints)}"
        return f"Problem({self.instance.name}, n={self.n}, robots={self.n_robots}, {self.mode}{extra})"


#: Entries per chunk of :func:`slot_distances` (and the LS candidate search): the temporaries of
#: a chunk stay near 100 MB whatever the size.
PAIR_CHUNK = 4_000_000


def slot_distances(problem: Problem, nodes, end_of) -> np.ndarray:
    """``(N, N)`` float64 distances between slots standing for ``nodes`` (``-1`` = padding:
    distance 0 to everything), travelled row → column: a slot with ``end_of[j] = k ≥ 0`` is
    robot ``k``'s start, and arriving there means arriving at robot ``k``'s end — the start
    again on closed routes, 0 on an open path, the end node's distance otherwise. So a closed
    cycle of slots through robot ``k``'s start slot has exactly robot ``k``'s route length
    (every device form measures routes this way). With dwell times (``service``, robots of one
    speed ``v``) a leg between slots ``i ≠ j`` holds ``v · (s_i + s_j) / 2`` more: every node of
    a cycle ends two legs, so the cycle holds ``v · Σ s`` more, its time ``L / v + Σ s`` — the
    route's time, on closed routes and open paths alike (the leg to an open end holds
    ``v · s_last / 2``)."""
    N = np.asarray(nodes).size
    D = np.empty((N, N), dtype=np.float64)
    for rows, block in slot_distance_rows(problem, nodes, end_of):
        D[rows] = block
    return D


def slot_distance_rows(problem: Problem, nodes, end_of, rows=None):
    """The rows of :func:`slot_distances` (the same values) in chunks of about
    :data:`PAIR_CHUNK` entries, without the ``(N, N)`` matrix: yields ``(slice, (r, N) float64)``
    over ``rows`` (a ``slice`` of the slots; default all)."""
    nodes = np.asarray(nodes, dtype=np.int64)
    valid = nodes >= 0
    safe = np.where(valid, nodes, 0)
    N = safe.size
    rows = slice(0, N) if rows is None else rows
    ends = problem.robot_ends
    end_of = np.asarray(end_of, dtype=np.int64)
    # (slot column, the node its robot ends at) of each end slot of open-ended or fixed-end routes
    end_at = (
        []
        if ends is None or problem.closed
        else [(j, int(ends[end_of[j]])) for j in np.flatnonzero(end_of >= 0)]
    )
    padded = not valid.all()
    half = None if problem.service is None else problem.service_times[safe] * float(problem.speed[0]) / 2
    step = max(1, PAIR_CHUNK // max(N, 1))  # rows per chunk: no (N, N, 2) temporaries
    for s in range(rows.start, rows.stop, step):
        r = slice(s, min(s + step, rows.stop))
        D = np.asarray(problem.instance.pair(safe[r, None], safe[None, :]), dtype=np.float64)
        for j, e in end_at:
            D[:, j] = 0.0 if e == OPEN else problem.instance.pair(safe[r], np.full(r.stop - r.start, e))
        if half is not None:  # dwell times folded into the legs (the slots' nodes; depots 0)
            D += half[r, None] + half[None, :]
        if padded:
            D[~valid[r]] = 0.0
            D[:, ~valid] = 0.0
        i = np.arange(r.start, r.stop)
        D[i - r.start, i] = 0.0
        yield r, D


def as_routes(routes: Sequence) -> list[np.ndarray]:
    """Normalise a route list to a list of 1-D int64 arrays (``ValueError`` naming the route
    otherwise: not a sequence of whole numbers within int64)."""
    if isinstance(routes, (str, bytes)) or not isinstance(routes, (Sequence, np.ndarray)):
        raise ValueError(f"routes: expected a list of routes, got {routes!r}")
    out = []
    for k, r in enumerate(routes):
        try:
            a = np.asarray(r)
        except ValueError:  # ragged nesting
            raise ValueError(f"routes[{k}]: expected a 1-D sequence of node ids, got {r!r}") from None
        if a.size == 0:
            a = a.astype(np.int64).reshape(0)
        if a.ndim != 1:
            raise ValueError(f"routes[{k}]: expected a 1-D sequence of node ids, got shape {a.shape}")
        whole = a.dtype.kind in "iu" or (
            a.dtype.kind == "f" and bool(np.all(np.isfinite(a))) and bool(np.all(np.mod(a, 1) == 0))
        )
        if a.size and (not whole or np.any(np.abs(a.astype(np.float64)) >= 2.0**63)):
            raise ValueError(f"routes[{k}]: node ids must be integers, got {r!r}"[:200])
        out.append(a.astype(np.int64))
    return out
