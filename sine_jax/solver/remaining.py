"""The problem a replanning state leaves (:func:`remaining_problem`) and the solution the
replanning search starts from (:func:`warm_routes`), on the host; :mod:`.replan` solves it.

A state (:data:`STATE_FIELDS`) says which targets were visited, which robots dropped out,
where the others are and which targets were added or removed. The problem left keeps the
model's own fields: robot ``k`` starts at its position (``Problem.depots``, one node per
robot) and ends where its original route ended (``Problem.ends``: its original depot as an
end node, or ``"open"``), so "at node ``p``, back to depot ``d``" is exact, no approximation.
A position or added target given as a point ``(x, y)`` becomes a new node of the instance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from ..objectives import evaluate, validate
from ..problem.instance import Instance
from ..problem.problem import OPEN, Problem
from .result import Result

#: The fields of a replanning state (``replan(..., state)``).
STATE_FIELDS = ("positions", "done", "failed", "added", "removed")


# ------------------------------------------------------------------------------ the state
def _whole(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _items(state: Mapping, name: str) -> list:
    """``state[name]`` as a list (absent or ``None``: empty); ``ValueError`` naming it when it
    is not a list of entries."""
    v = state.get(name)
    if v is None:
        return []
    if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, (Sequence, np.ndarray)):
        raise ValueError(f"{name}: expected a list, got {v!r}")
    return list(v)


def _point(v) -> tuple[float, float] | None:
    """``v`` as a finite ``(x, y)`` point, or ``None`` when it is not one."""
    if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, (Sequence, np.ndarray)) or len(v) != 2:
        return None
    try:
        x, y = float(v[0]), float(v[1])
    except (TypeError, ValueError):
        return None
    return (x, y) if math.isfinite(x) and math.isfinite(y) and not isinstance(v[0], bool) else None


def _robots(state: Mapping, m: int) -> set[int]:
    out = set()
    for v in _items(state, "failed"):
        if not _whole(v) or not 0 <= int(v) < m:
            raise ValueError(f"failed: {v!r} is not a robot of the problem (0..{m - 1})")
        out.add(int(v))
    if len(out) == m:
        raise ValueError(f"failed: every robot ({', '.join(map(str, sorted(out)))}) failed; none is left")
    return out


def _targets(state: Mapping, name: str, problem: Problem) -> set[int]:
    """``state[name]`` as a set of the problem's targets (``ValueError`` naming any other)."""
    is_target = np.zeros(problem.n, dtype=bool)
    is_target[problem.targets] = True
    out = set()
    for v in _items(state, name):
        if not _whole(v) or not 0 <= int(v) < problem.n or not is_target[int(v)]:
            raise ValueError(f"{name}: {v!r} is not a target of the problem (a node that is no depot or end)")
        out.add(int(v))
    return out


def _need_points(problem: Problem, name: str, v) -> None:
    inst = problem.instance
    if inst.metric == "explicit" or inst.legs is not None:
        why = "explicit weights" if inst.metric == "explicit" else "a terrain's paths"
        raise ValueError(
            f"{name}: the point {list(v)} needs distances from coordinates; the instance has {why}"[:300]
        )


class _Scene(NamedTuple):
    """A state resolved against its problem, in *extended* node ids (the instance's nodes, then
    the new points: ``n``, ``n + 1`` …)."""

    points: list  # (x, y) of the new nodes, in id order
    survivors: list  # original robot ids still flying
    positions: list  # per survivor: its extended node id (None: free cycles without positions)
    done: set  # targets visited (positions on targets included)
    remaining: list  # extended ids of the targets left, sorted
    visited: list  # per original robot: the done targets of its previous route, in order


def _positions(state: Mapping, problem: Problem, routes, done: set, points: list) -> list:
    """Each robot's position as an extended node id (``None`` where it has none); a point is
    appended to ``points``. Default: the last done target of its route, else its start (free
    cycles: none)."""
    raw = state.get("positions")
    m = problem.n_robots
    if raw is None:
        raw = [None] * m
    elif isinstance(raw, (str, bytes, Mapping)) or not isinstance(raw, (Sequence, np.ndarray)):
        raise ValueError(f"positions: expected one entry per robot ({m}), got {raw!r}")
    elif len(raw) != m:
        raise ValueError(f"positions: expected one entry per robot ({m}), got {len(raw)}: {list(raw)}")
    out: list[int | None] = []
    dep = problem.robot_depots
    starts: list[int | None] = [None] * m if dep is None else [int(d) for d in dep]
    for k, v in enumerate(raw):
        if v is None and starts[k] is None:  # free cycles: no position unless given
            out.append(None)
        elif v is None:
            last = [int(t) for t in routes[k] if int(t) in done]
            out.append(last[-1] if last else starts[k])
        elif _whole(v) and 0 <= int(v) < problem.n:
            out.append(int(v))
        elif _point(v) is not None:
            _need_points(problem, f"positions[{k}]", v)
            points.append(_point(v))
            out.append(problem.n + len(points) - 1)
        else:
            raise ValueError(
                f"positions[{k}]: expected a node id in [0, {problem.n}), an (x, y) point or null, got {v!r}"
            )
    return out


def _added(state: Mapping, problem: Problem, remaining: set, points: list) -> list[int]:
    """The added targets as extended ids: nodes of the instance that are no target left, or
    new points (appended to ``points``)."""
    out = []
    for v in _items(state, "added"):
        if _whole(v) and 0 <= int(v) < problem.n:
            if int(v) in remaining:
                raise ValueError(f"added: node {int(v)} is a target already")
            out.append(int(v))
        elif _point(v) is not None:
            _need_points(problem, "added", v)
            points.append(_point(v))
            out.append(problem.n + len(points) - 1)
        else:
            raise ValueError(f"added: expected a node id in [0, {problem.n}) or an (x, y) point, got {v!r}")
    return out


def _scene(problem: Problem, routes: list, state: Mapping) -> _Scene:
    """The state checked against ``problem`` and its previous ``routes``."""
    if not isinstance(state, Mapping):
        raise ValueError(f"state: expected a dict with fields {', '.join(STATE_FIELDS)}, got {state!r}")
    for k in state:
        if k not in STATE_FIELDS:
            raise ValueError(f"state: unknown field {k!r}; known: {', '.join(STATE_FIELDS)}")
    failed = _robots(state, problem.n_robots)
    done = _targets(state, "done", problem)
    removed = _targets(state, "removed", problem)
    points: list = []
    added_first = _added(state, problem, set(problem.targets.tolist()) - done - removed, points)
    survivors = [k for k in range(problem.n_robots) if k not in failed]
    pos_all = _positions(state, problem, routes, done, points)
    positions = [pos_all[k] for k in survivors]
    if problem.robot_depots is None and any(p is not None for p in positions) and None in positions:
        k = survivors[positions.index(None)]
        raise ValueError(f"positions[{k}]: missing; free cycles take a position for every robot or for none")
    # what each robot flew through: the done targets of its route, and the one it stands on
    visited = [[int(t) for t in r if int(t) in done or int(t) == pos_all[k]] for k, r in enumerate(routes)]
    is_target = set(problem.targets.tolist())
    done |= {p for p in positions if p is not None and p in is_target}
    ends = _end_nodes(problem, survivors)
    for t in added_first:
        if t in positions or t in ends:
            raise ValueError(f"added: node {t} is where a robot starts or ends")
    remaining = sorted((is_target - done - removed) | set(added_first))
    return _Scene(points, survivors, positions, done, remaining, visited)


def _end_nodes(problem: Problem, survivors: list) -> set[int]:
    ends = problem.robot_ends
    return set() if ends is None else {int(ends[k]) for k in survivors if ends[k] != OPEN}


# ------------------------------------------------------------------------------ the problem left
def _extended(inst: Instance, points: list) -> Instance:
    """``inst`` with ``points`` appended as nodes ``n``, ``n + 1`` … (``inst`` itself when
    there are none); labels ``"point-i"``."""
    if not points:
        return inst
    assert inst.coords is not None  # _need_points refused the others
    meta = dict(inst.meta)
    if meta.get("labels") is not None:
        meta["labels"] = [*meta["labels"], *(f"point-{i}" for i in range(len(points)))]
    coords = np.concatenate([inst.coords, np.asarray(points, dtype=np.float64)])
    return inst.replace(coords=coords, meta=meta)


def _sub_instance(ext: Instance, nodes: np.ndarray) -> Instance:
    """``ext`` restricted to ``nodes`` (extended ids, sorted): node ``i`` of the result is
    ``nodes[i]``. It keeps no record of a file or terrain to rebuild it from (it is none)."""
    meta = {k: v for k, v in ext.meta.items() if k not in ("source", "terrain_spec", "snapped")}
    if meta.get("labels") is not None:
        meta["labels"] = [meta["labels"][int(i)] for i in nodes]
    changes: dict[str, Any] = {"name": f"{ext.name}-replan", "meta": meta}
    if ext.coords is not None:
        changes["coords"] = ext.coords[nodes]
    if ext.weights is not None:
        changes["weights"] = ext.weights[np.ix_(nodes, nodes)]
    if ext.legs is not None:
        legs = ext.legs
        changes["legs"] = lambda i, j: legs(int(nodes[i]), int(nodes[j]))
    return ext.replace(**changes)


def _travelled(problem: Problem, ext: Instance, scene: _Scene) -> np.ndarray:
    """``(m,)`` length each robot flew: its start → the done targets of its route in their
    order → its position (0 on free cycles; ``nan`` for a failed robot)."""
    out = np.full(problem.n_robots, np.nan)
    starts = problem.robot_depots
    for k, p in zip(scene.survivors, scene.positions):
        if starts is None:
            out[k] = 0.0
            continue
        path = np.array([int(starts[k]), *scene.visited[k], p], dtype=np.int64)
        out[k] = float(np.sum(ext.pair(path[:-1], path[1:])))
    return out


def _node_field(values, nodes: np.ndarray, n: int, targets: np.ndarray, fixed: set, blank):
    """A per-node field (a tuple over the original nodes, or ``None``) on ``nodes`` (extended
    ids): ``blank`` on the new problem's ``fixed`` nodes (new ids); on a new point the value
    every original target shares, else ``blank``."""
    if values is None:
        return None
    vals = list(values)
    shared = {vals[int(i)] for i in targets}
    extra = shared.pop() if len(shared) == 1 else blank
    return tuple(blank if j in fixed else vals[int(i)] if i < n else extra for j, i in enumerate(nodes))


class Remaining(NamedTuple):
    """The problem left by a state (:func:`remaining_problem`).

    Attributes:
      problem: the :class:`~sine_jax.Problem` to solve: the targets left, the surviving robots.
      nodes: ``(n',)`` its node ``i`` is node ``nodes[i]`` of the original instance, or the new
        point ``nodes[i] − n`` of ``points`` where ``nodes[i] >= n``.
      robots: ``(m',)`` its robot ``j`` is robot ``robots[j]`` of the original problem.
      points: ``(p, 2)`` the new points (added targets, then positions, given as ``(x, y)``).
      travelled: ``(m,)`` length each original robot flew before the replanning (its start →
        its done targets → its position; 0 on free cycles; ``nan`` for a failed robot), in the
        instance's length units.
      done: the targets visited (positions on targets included).
    """

    problem: Problem
    nodes: np.ndarray
    robots: np.ndarray
    points: np.ndarray
    travelled: np.ndarray
    done: frozenset


def _starts_ends(problem: Problem, scene: _Scene, idx: dict):
    """The new problem's ``depots`` and ``ends``: each survivor starts at its position and ends
    where it ended (its end node, or ``"open"``); free cycles pass through the positions."""
    if problem.robot_depots is None:
        if scene.positions and scene.positions[0] is None:
            return None, "start"
        ends: Any = "start"
    else:
        e_all = np.asarray(problem.robot_ends)
        ends = tuple(
            "open" if e_all[k] == OPEN else "start" if int(e_all[k]) == p else idx[int(e_all[k])]
            for k, p in zip(scene.survivors, scene.positions)
        )
    dep = [idx[p] for p in scene.positions]
    return (dep[0] if len(set(dep)) == 1 else tuple(dep)), ends


def _per_robot(problem: Problem, scene: _Scene, travelled: np.ndarray) -> dict:
    """The per-robot fields of the new problem: bounds less the targets each robot visited,
    ranges less what it flew, capacities less what it delivered, speeds and skills kept."""
    S = scene.survivors
    gone = np.array([len(scene.visited[k]) for k in S], dtype=np.int64)
    kw: dict[str, Any] = {}
    if problem.min_targets is not None:
        kw["min_targets"] = tuple(int(v) for v in np.maximum(1, np.asarray(problem.min_targets)[S] - gone))
    if problem.max_targets is not None:
        hi = np.asarray(problem.max_targets)[S] - gone
        if np.any(hi < 1):
            j = int(np.argmax(hi < 1))
            raise ValueError(
                f"max_targets: robot {S[j]} visited all {hi[j] + gone[j]} of its targets already"
            )
        kw["max_targets"] = tuple(int(v) for v in hi)
    if problem.speeds is not None:
        kw["speeds"] = tuple(float(problem.speed[k]) for k in S)
    if problem.max_length is not None:
        left = problem.length_limit[S] - travelled[S]
        if np.any(left <= 0):
            j = int(np.argmax(left <= 0))
            raise ValueError(
                f"max_length: robot {S[j]} flew {travelled[S[j]]:.6g} of its {problem.length_limit[S[j]]:.6g}"
            )
        kw["max_length"] = tuple(float(v) for v in left)
    if problem.capacity is not None:
        q = problem.demand
        left = problem.capacities[S] - np.array([q[scene.visited[k]].sum() for k in S])
        if np.any(left <= 0):
            j = int(np.argmax(left <= 0))
            raise ValueError(f"capacity: robot {S[j]} delivered all of its {problem.capacities[S[j]]:.6g}")
        kw["capacity"] = tuple(float(v) for v in left)
    if problem.skills is not None:
        kw["skills"] = tuple(problem.skills[k] for k in S)
    return kw


def _per_node(problem: Problem, nodes: np.ndarray, fixed: set) -> dict:
    """The per-node fields of the new problem on ``nodes``: dwell times, demands, skills needed
    and rewards kept (0 / none on the starts and ends; a new point takes the value every
    original target shares, else 0 / none / required)."""
    if problem.windows is not None:
        raise ValueError(
            "windows: replanning a problem with time windows is not supported (the state holds no clock)"
        )
    n, t = problem.n, problem.targets
    kw: dict[str, Any] = {}
    for name, blank in (("service", 0.0), ("demands", 0.0), ("prizes", 0.0), ("requires", frozenset())):
        kw[name] = _node_field(getattr(problem, name), nodes, n, t, fixed, blank)
    if problem.required is not None:
        kw["required"] = _node_field(problem.required, nodes, n, t, fixed, True)
    return kw


def remaining_problem(problem: Problem, previous, state: Mapping | None = None) -> Remaining:
    """The problem a state leaves (module docstring): the targets left (the problem's, less
    ``done`` and ``removed`` and those a robot stands on, plus ``added``), the robots not
    ``failed``, each starting at its position and ending where the original route ended (its
    end node, back at its original start, or open), with what is left of its range, its size
    bounds and its capacity after the part of its previous route it flew.

    Args:
      problem: the problem ``previous`` solved.
      previous: its solution: a :class:`~sine_jax.Result` or ``m`` routes.
      state: see :func:`replan`.
    Returns:
      a :class:`Remaining`.
    Raises:
      ValueError: naming the field and value at fault.
    """
    routes = previous_solution(problem, previous)[0]
    scene = _scene(problem, routes, state or {})
    ext = _extended(problem.instance, scene.points)
    travelled = _travelled(problem, ext, scene)
    fixed_ext = {p for p in scene.positions if p is not None} | _end_nodes(problem, scene.survivors)
    nodes = np.array(sorted(fixed_ext | set(scene.remaining)), dtype=np.int64)
    if len(scene.remaining) < len(scene.survivors):
        raise ValueError(
            f"state: {len(scene.remaining)} target(s) left for {len(scene.survivors)} robots; every robot "
            f"visits at least one (drop robots with failed=[...])"
        )
    idx = {int(v): i for i, v in enumerate(nodes)}
    depots, ends = _starts_ends(problem, scene, idx)
    per_robot = _per_robot(problem, scene, travelled)
    per_node = _per_node(problem, nodes, {idx[v] for v in fixed_ext})
    try:
        new = Problem(
            _sub_instance(ext, nodes), len(scene.survivors), depots, ends=ends, **per_robot, **per_node
        )
    except ValueError as e:  # its node i is nodes[i], its robot j survivors[j]
        raise ValueError(f"{e} (in the problem the state leaves; {_map_text(nodes)})") from None
    return Remaining(
        new,
        nodes,
        np.asarray(scene.survivors, dtype=np.int64),
        np.asarray(scene.points, dtype=np.float64).reshape(-1, 2),
        travelled,
        frozenset(scene.done),
    )


def _map_text(nodes: np.ndarray) -> str:
    """``nodes`` (the problem left's node → original node) for an error message: the first 12."""
    head = ", ".join(str(int(v)) for v in nodes[:12])
    return f"its nodes 0, 1, … are the original nodes {head}" + (", …" if nodes.size > 12 else "")


def previous_solution(problem: Problem, previous) -> tuple[list[np.ndarray], np.ndarray]:
    """The previous solution's routes (validated) and lengths."""
    routes = previous.routes if isinstance(previous, Result) else previous
    try:
        rs = validate(problem, routes, check_range=False)
    except ValueError as e:
        raise ValueError(f"previous: {e}") from None
    return rs, evaluate(problem, rs, check_range=False).lengths


# ------------------------------------------------------------------------------ the warm start
def _insertion(problem: Problem, j: int, route: list, t: int) -> tuple[float, int]:
    """The cheapest place for target ``t`` in robot ``j``'s ``route`` (new ids): its added
    length and the index it goes in at."""
    d = problem.instance.pair
    if problem.robot_depots is None:  # a free cycle
        if not route:
            return 0.0, 0
        a = np.asarray(route)
        b = np.roll(a, -1)
        at = 1
    else:
        seq = np.asarray(problem.route_nodes(j, route))
        a, b, at = seq[:-1], seq[1:], 0
    cost = d(a, np.full(a.size, t)) + d(np.full(b.size, t), b) - d(a, b) if a.size and b.size else np.zeros(0)
    ends = problem.robot_ends
    if ends is not None and ends[j] == OPEN:  # after the last stop
        cost = np.append(cost, d(np.array([seq[-1]]), np.array([t])))
    i = int(np.argmin(cost))
    return float(cost[i]), i + at


def _insert(problem: Problem, routes: list, t: int, allowed: np.ndarray, hi: np.ndarray) -> None:
    """Put target ``t`` where it adds the least length (among robots with room that may visit it)."""
    best: tuple[float, int, int] | None = None
    for j, r in enumerate(routes):
        if len(r) >= hi[j] or not allowed[j, t]:
            continue
        c, i = _insertion(problem, j, r, t)
        if best is None or c < best[0]:
            best = (c, j, i)
    if best is None:  # nowhere within the bounds: the least full robot that may visit it
        j = min((j for j in range(len(routes)) if allowed[j, t]), key=lambda j: len(routes[j]), default=0)
        best = (0.0, j, _insertion(problem, j, routes[j], t)[1])
    routes[best[1]].insert(best[2], t)


def _fill(problem: Problem, routes: list, allowed: np.ndarray) -> None:
    """Give every robot its least number of targets: the one of another robot (above its own
    least) that is cheapest to insert."""
    lo = problem.bounds[0]
    for j in range(len(routes)):
        while len(routes[j]) < lo[j]:
            donors = [
                (d, t) for d, r in enumerate(routes) if d != j and len(r) > lo[d] for t in r if allowed[j, t]
            ]
            if not donors:
                return  # the search's own repair takes over (validate refuses what it cannot)
            d, t = min(donors, key=lambda dt: _insertion(problem, j, routes[j], dt[1])[0])
            routes[d].remove(t)
            routes[j].insert(_insertion(problem, j, routes[j], t)[1], t)


def warm_routes(rem: Remaining, previous_routes: Sequence) -> list[np.ndarray]:
    """The start of the replanning search on ``rem.problem`` (new node ids): each surviving
    robot's previous route restricted to the targets left, in its order; every target left on
    no such route (a failed robot's, in its route's order, then the added ones) put in by
    cheapest insertion within the size bounds and skills; then every robot given its least
    number of targets."""
    p = rem.problem
    idx = {int(v): i for i, v in enumerate(rem.nodes)}
    left = set(p.targets.tolist())
    routes = [[idx[int(t)] for t in previous_routes[k] if idx.get(int(t)) in left] for k in rem.robots]
    placed = {t for r in routes for t in r}
    order = [idx[int(t)] for r in previous_routes for t in r if idx.get(int(t)) in left]
    order += sorted(left)
    required = p.required_mask
    allowed, hi = p.allowed, p.bounds[1]
    for t in dict.fromkeys(order):
        if t not in placed and required[t]:
            _insert(p, routes, t, allowed, hi)
            placed.add(t)
    _fill(p, routes, allowed)
    return [np.asarray(r, dtype=np.int64) for r in routes]
