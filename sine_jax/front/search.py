"""``front``: the whole total-vs-max trade-off in one batched, time-limited search.

A weighted sum ``J(λ) = λ·Σ L_k + (1−λ)·max L_k`` reaches only the supported points of the
front (its convex hull); the others need the ε-constraint: the least total with every route
at most ``ε``. :func:`front` (``method="auto"`` / ``"epsilon"``) finds the two ends and then
fills the front with ε-constraint searches, all seeds × ``points`` searches in one batch:

1. **The ends** (:data:`ENDS_SHARE` of the time): sine+ at ``λ = 0`` for every seed in one
   batch, and at ``λ = 1`` from the Christofides tour cut into the routes of least total where
   sine+ alone would cut it (:func:`~sine_jax.algorithms.sine_plus.choose_partition`; else in
   the same batch).
2. **ε rounds** (the rest, :data:`ROUNDS` rounds): the ILS alone (its LS on don't-look bits,
   :data:`EPS_ROUND_OPTIONS`), batched over every seed ×
   ``points`` members: the two ends continue (``λ = 0`` and ``λ = 1`` from the archive's best
   solution for each; the archive also holds the Christofides tour cut for least total and
   for least max, :func:`seed_points`), one ε search probes below the least max found
   (:data:`PROBE_STEP`), and ``points − 3`` ε-constraint searches (``λ = 1``, each route at
   most ``ε``) are placed in the largest gaps of the current front (:func:`place_eps`, gaps
   measured in the normalised objective plane), each warm-started from its neighbour — the
   archive's least-total solution within its ``ε``. Before each round, with one shared depot
   (:func:`eps_splits_apply`), giant tours (the Christofides tour, the archive's least-total
   solution and each ε's start, :func:`chain` ed) are cut at each ``ε`` into the least-total
   routes within it (:func:`eps_split`, as HGS's Split), and the cuts join the archive. The
   ILS program is compiled once; each round only hands it new ``λ``, ``ε`` and starting
   solutions.

Every solution any member ends with joins the archive; the :class:`~.model.Front` is the
archive's non-dominated points, each re-scored on the host in float64. ``method="lambda"`` is
the plain weighted-sum sweep (:func:`lambda_grid`, any algorithm) for the whole time. The
shares and counts here were chosen on the development cells of ``benchmarks/front.py``
(docs/front.md gives the measurements).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import jax
import numpy as np

from .. import _device, _stop
from .. import algorithms as _alg
from ..algorithms import sine_plus
from ..colony.types import Params
from ..objectives import evaluate
from ..priors import partition
from ..priors.initial_tour import christofides
from ..priors.split import cut_order, size_bounds
from ..problem.problem import Problem
from ..solver import loop, solve, solve_batch
from ..solver import stop as stops
from ..solver.api import check_seed, params_for, seed_keys
from .model import Front, FrontPoint, non_dominated

#: The search methods of :func:`front`.
METHODS = ("auto", "lambda", "epsilon")
#: Share of the time limit the ends' searches may spend (the ε rounds get the rest).
ENDS_SHARE = 0.35
#: ε rounds after the λ stage (each re-places the ε values in the front's largest gaps).
ROUNDS = 3
#: The probe below the min-max end: one ε search per round at ``(1 − step)·`` the least max
#: found, from that solution; ``step`` starts here and grows by PROBE_GROW after a round whose
#: probe held (ended within its ε), shrinks by PROBE_SHRINK after one that did not.
PROBE_STEP = 0.03
PROBE_GROW = 1.5
PROBE_SHRINK = 0.5
#: The ε rounds' sine+ options where the caller gives none: don't-look bits (each round's LS
#: scans the nodes the kick changed, :data:`~sine_jax.algorithms.sine_plus.ACTIVE` per trip,
#: then sweeps every node; more ILS rounds per second than full scans). The ends' first searches
#: keep sine+'s own defaults. Chosen on the development cells of benchmarks/front.py
#: (docs/front.md, "How these shares and counts were chosen"); soft range limits
#: (``soft_range=True``) were tried there too and lost on lin318-5s-b.
EPS_ROUND_OPTIONS: dict[str, Any] = {"active": sine_plus.ACTIVE}
#: Before each ε round, cut giant tours at each ε (:func:`eps_split`) into the archive, so each
#: ε search may start from a cut of the best tour within its ε (where :func:`eps_splits_apply`).
EPS_SPLITS = True
#: … up to this many targets (the cuts read the whole distance matrix).
EPS_SPLIT_MAX_TARGETS = 2000
#: ``FrontPoint.source`` of an ε round's members: the two ends, the probe, the gap searches.
_SOURCES = ("lambda", "lambda", "probe", "epsilon")


def _check(time_limit, points, method, seeds, algorithm) -> list[int]:
    if (
        isinstance(time_limit, bool)
        or not isinstance(time_limit, (int, float, np.number))
        or not np.isfinite(time_limit)
        or not time_limit > 0
    ):
        raise ValueError(f"time_limit: must be a finite number of seconds > 0, got {time_limit!r}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise ValueError(f"points: must be an integer >= 2, got {points!r}")
    if method not in METHODS:
        raise ValueError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    if isinstance(seeds, (int, np.integer)):
        raise ValueError(f"seeds: expected a sequence of seeds, got {seeds!r}")
    seed_list = [check_seed("seeds", s) for s in seeds]
    if not seed_list:
        raise ValueError("seeds: need at least one seed")
    _alg.get(algorithm)  # a ValueError naming it when unknown
    if method == "epsilon" and algorithm != "sine+":
        raise ValueError(
            f"method: {method!r} needs algorithm 'sine+' (ε-constraint and warm starts); "
            f"use method='lambda' with {algorithm!r}"
        )
    return seed_list


def lambda_grid(problem: Problem, k: int) -> list[float]:
    """``k`` values of ``λ``: 0, 1 and ``k − 2`` between, spaced geometrically below
    ``2 / (m + 1)`` — where ``J(λ)``'s answer moves: ``λ·Σ ≈ λ·m·max`` outweighs
    ``(1 − λ)·max`` from about ``1 / (m + 1)`` on."""
    if k == 2:
        return [0.0, 1.0]
    top = min(1.0, 2.0 / (problem.n_robots + 1))
    inner = top * np.geomspace(1.0, 1.0 / 16.0, k - 2)[::-1] if k > 2 else np.zeros(0)
    return [0.0, *(float(x) for x in inner), 1.0]


def place_eps(points: Sequence, k: int) -> list[float]:
    """``k`` ε values in the largest gaps of a front (points sorted by total, so by
    decreasing max): a gap's length is the distance between its two points with both
    objectives scaled to [0, 1] over the front; each value goes to the gap with the largest
    length per value placed in it, and a gap's values split its range of ``max`` evenly."""
    pts = non_dominated(points)
    if len(pts) < 2 or k <= 0:
        return []
    tot = np.array([p.total for p in pts])
    mx = np.array([p.max for p in pts])
    span_t, span_m = max(np.ptp(tot), 1e-12), max(np.ptp(mx), 1e-12)
    gaps = np.hypot(np.diff(tot) / span_t, np.diff(mx) / span_m)
    count = np.zeros(gaps.size, dtype=np.int64)
    for _ in range(k):
        count[np.argmax(gaps / (count + 1))] += 1
    out = []
    for i, c in enumerate(count):
        hi, lo = mx[i], mx[i + 1]  # max decreases along the front
        out += [float(lo + (hi - lo) * j / (c + 1)) for j in range(1, c + 1)]
    return sorted(out)


def seed_points(problem: Problem) -> list[FrontPoint]:
    """Two whole-team solutions cut from the Christofides tour, for the ends' searches to start
    from: the cut into routes of least total (``"split"``) and of least max (``"split-max"``)
    (:func:`sine_jax.priors.partition`); each route visits its stretch in tour order. Free
    cycles or one shared depot, up to :data:`~sine_jax.algorithms.sine_plus.SPLIT_MAX_TARGETS`
    targets (none otherwise)."""
    if problem.mode == "per_robot" or problem.n_targets > sine_plus.SPLIT_MAX_TARGETS:
        return []
    tour = _tour_order(problem)
    out = []
    for method in ("split", "split-max"):
        labels = partition(problem, method)  # (n,): each target's robot, -1 on the depot
        routes = [tour[labels[tour] == k].astype(np.int64) for k in range(problem.n_robots)]
        out.append(_point(problem, routes, None, None, 0, method))
    return out


def _tour_order(problem: Problem) -> np.ndarray:
    """The Christofides tour; with one shared depot read from it on, the depot left out."""
    tour = christofides(problem).tour
    if problem.mode == "shared":
        at = int(np.flatnonzero(tour == Problem.depot_list(problem.depots)[0])[0])
        tour = np.roll(tour, -at)[1:]
    return tour


def chain(problem: Problem, d: np.ndarray, routes) -> np.ndarray:
    """A shared-depot solution's routes chained into one visiting order: from the depot on,
    each next route (either way round) the one whose first target lies nearest (in ``d``, the
    distance matrix) the end of the last."""
    left = [np.asarray(r, dtype=np.int64) for r in routes if len(r)]
    at, out = Problem.depot_list(problem.depots)[0], []
    while left:
        i, flip = min(
            ((i, f) for i in range(len(left)) for f in (False, True)),
            key=lambda t: d[at, left[t[0]][-1 if t[1] else 0]],
        )
        r = left.pop(i)
        r = r[::-1] if flip else r
        out.append(r)
        at = int(r[-1])
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def eps_splits_apply(problem: Problem) -> bool:
    """Whether :func:`eps_split` cuts are exact solutions here: one shared depot, closed routes,
    one speed, no range limits or other constraints."""
    sp = problem.speed
    return (
        problem.mode == "shared"
        and problem.closed
        and bool(np.all(sp == sp[0]))
        and not np.isfinite(problem.length_limit).any()
        and not problem.constraints
        and problem.n_targets <= EPS_SPLIT_MAX_TARGETS
    )


def eps_split(problem: Problem, d: np.ndarray, order: np.ndarray, eps: float, seed: int) -> FrontPoint | None:
    """The least-total cut of the visiting ``order`` into the robots' routes, each at most
    ``eps`` long and within the size bounds (:func:`~sine_jax.priors.split.cut_order`,
    ``d`` the distance matrix): the ε-constraint's answer among the cuts of one giant tour, as
    HGS's Split reads a giant tour; ``None`` where no cut fits. Needs :func:`eps_splits_apply`."""
    lo, hi = size_bounds(problem)
    dep = Problem.depot_list(problem.depots)[0]
    got = cut_order(d, order, dep, lo, hi, eps=eps * float(problem.speed[0]) * (1 - 1e-9))
    return None if got is None else _point(problem, got[1], 1.0, eps, seed, "split")


def _start_for(archive: list, eps: float) -> FrontPoint:
    """The warm start of an ε search: the archive's least-total solution within ``eps``
    (else the one of least max)."""
    ok = [p for p in archive if p.max <= eps]
    return min(ok, key=lambda p: (p.total, p.max)) if ok else min(archive, key=lambda p: (p.max, p.total))


def _splits_for(problem: Problem, d, archive: list, eps: Sequence[float], tours: list, seed: int) -> list:
    """:func:`eps_split` of each finite ε over the given giant tours, the archive's least-total
    solution chained and the ε's own warm start chained (:func:`chain`)."""
    out: list[FrontPoint] = []
    best_tot = chain(problem, d, min(archive, key=lambda p: (p.total, p.max)).routes)
    for e in sorted({float(e) for e in eps if np.isfinite(e)}):
        orders = [*tours, best_tot, chain(problem, d, _start_for(archive, e).routes)]
        seen: set[bytes] = set()
        for o in orders:
            if o.tobytes() in seen:
                continue
            seen.add(o.tobytes())
            pt = eps_split(problem, d, o, e, seed)
            if pt is not None:
                out.append(pt)
    return out


def _point(problem: Problem, routes, lam, eps, seed: int, source: str) -> FrontPoint:
    ev = evaluate(problem, routes, lam=1.0)
    return FrontPoint(
        total=float(ev.total),
        max=float(ev.max),
        routes=tuple(np.asarray(r, dtype=np.int64) for r in routes),
        lam=None if lam is None else float(lam),
        eps=None if eps is None or not np.isfinite(eps) else float(eps),
        seed=int(seed),
        source=source,
    )


def _batch_params(base: Params, lams: Sequence[float], epss: Sequence[float]):
    """A batch of Params (float32 leaves with a leading axis) with these λ and ε."""
    rows = [base._replace(lam=lam, eps=eps) for lam, eps in zip(lams, epss)]
    return jax.tree.map(lambda *xs: _device.put(np.asarray(xs, dtype=np.float32)), *rows)


def _lambda_front(problem, seed_list, stop: stops.Criterion, points, algorithm, progress, kw) -> Front:
    """``method="lambda"``: one batched λ sweep (:func:`lambda_grid`) until ``stop`` (the
    whole time)."""
    time_limit = _seconds(stop)
    lams = lambda_grid(problem, points)
    runs = solve_batch(problem, algorithm, seeds=seed_list, lams=lams, stop=stop, progress=progress, **kw)
    pts = [_point(problem, r.routes, lams[i % len(lams)], None, r.seed, "lambda") for i, r in enumerate(runs)]
    meta = {"algorithm": algorithm, "method": "lambda", "time_limit": float(time_limit), "runs": len(pts)}
    return Front.from_points(pts, problem, meta)


#: The front's default time budget (wall seconds).
DEFAULT_TIME_LIMIT = 60.0


def _stop_for(time_limit, stop, method: str, algorithm: str) -> stops.Criterion:
    """The front's stopping criterion: ``stop`` (a :class:`~sine_jax.solver.stop.MaxRuntime`,
    with ``method="lambda"`` combined with any other criterion), or ``MaxRuntime(time_limit)``."""
    if stop is None:
        return stops.MaxRuntime(time_limit)
    if time_limit != DEFAULT_TIME_LIMIT:
        raise ValueError("stop: give stop= or time_limit, not both")
    stop = stops.check("stop", stop)
    secs = stops.runtime(stop)
    if secs is None or not np.isfinite(secs):
        raise ValueError(f"stop: the front needs a finite sj.MaxRuntime (its time budget), got {stop!r}")
    lam = method == "lambda" or (method == "auto" and algorithm != "sine+")
    if not lam and any(not isinstance(c, stops.MaxRuntime) for c in stop.parts()):
        raise ValueError(f"stop: the ε search stops on time only (sj.MaxRuntime), got {stop!r}")
    return stop


def _seconds(stop: stops.Criterion) -> float:
    """The front's time budget: ``stop``'s MaxRuntime (:func:`_stop_for` made sure of one)."""
    secs = stops.runtime(stop)
    assert secs is not None, "the front's stop has a MaxRuntime"
    return secs


def front(
    problem: Problem,
    time_limit: float = DEFAULT_TIME_LIMIT,
    points: int = 8,
    method: str = "auto",
    seeds: Sequence[int] = (0,),
    algorithm: str = "sine+",
    progress: bool | None = None,
    stop: stops.Criterion | None = None,
    **kw: Any,
) -> Front:
    """The trade-off front of ``problem`` between total travel and the longest route.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      time_limit: wall seconds for the whole front (every point, every seed, host preparation
        and compilation included).
      points: searches side by side per seed (the batch): the two ends, a probe below the
        least max and ``points − 3`` ε values in each ε round (``λ`` values with ``"lambda"``).
      method: ``"auto"`` (sine+: ``"epsilon"``; other algorithms: ``"lambda"``),
        ``"epsilon"`` (the ends, then ε-constraint searches in the largest gaps: the module's
        docstring) or ``"lambda"`` (weighted sums ``J(λ)`` only, for the whole time).
      seeds: run seeds; every seed's searches join one batch.
      algorithm: ``"sine+"`` (any registered algorithm with ``method="lambda"``).
      progress: show a progress bar.
      stop: instead of ``time_limit``, an ``sj.MaxRuntime(seconds)``; with
        ``method="lambda"`` it may be combined with the other criteria (``|``), which then
        stop each λ run (:mod:`sine_jax.solver.stop`).
      **kw: passed on to :func:`~sine_jax.solver.solve_batch` (``n_ants``, ``partition``,
        sine+'s options, Params fields).
    Returns:
      a :class:`~sine_jax.front.Front` of the non-dominated solutions found; its ``meta``
      says how (``method``, ``time_limit``, ``runtime`` seconds, ``runs``, ``rounds``).
    """
    t0 = time.perf_counter()
    seed_list = _check(time_limit, points, method, seeds, algorithm)
    if problem.required is not None and not problem.required_mask[problem.targets].all():
        raise ValueError(
            "required: the front trades total travel against the longest route; with optional "
            "targets the reward collected is a third objective, not supported by sj.front yet "
            "(sj.solve / solve_batch at several λ weigh all three)"
        )
    crit = _stop_for(time_limit, stop, method, algorithm)
    time_limit = _seconds(crit)
    if method == "lambda" or (method == "auto" and algorithm != "sine+"):
        return _lambda_front(problem, seed_list, crit, points, algorithm, progress, kw)
    with _stop.handling():  # a stop keeps what the archive holds by then
        archive, rounds, lams = _search(problem, seed_list, t0, time_limit, points, progress, kw)
    meta = {
        "algorithm": "sine+",
        "method": method,
        "time_limit": float(time_limit),
        "runtime": time.perf_counter() - t0,
        "runs": len(archive),
        "rounds": max(rounds, 0),
        "lams": lams,
        "stop_reason": "interrupted" if rounds < 0 else "time_limit",
    }
    return Front.from_points(archive, problem, meta)


def _search(problem, seed_list, t0, time_limit, points, progress, kw) -> tuple[list, int, list]:
    """The ends, then the ε rounds (module docstring): ``(archive, rounds run or -1 when a
    signal stopped the search, the ends' λ values)``. A signal before any solution exists
    raises :class:`~sine_jax._stop.Interrupted`."""
    split_end = sine_plus.choose_partition(problem, [1.0]) == "split"
    lams = [0.0] if split_end else [0.0, 1.0]  # λ = 1 alone from the tour's cut where it can
    n_ants = kw.pop("n_ants", 50)
    partition = kw.pop("partition", None)
    if partition is None:
        partition = sine_plus.choose_partition(problem, lams)
    cand = kw.pop("candidates", "auto")
    prep = _stop.call(sine_plus.prepare_plus, problem, n_ants, partition, cand, seed=0, chunk=25)
    stage1 = ENDS_SHARE * time_limit - (time.perf_counter() - t0)
    batch_share = len(lams) / (len(lams) + 1) if split_end else 1.0
    runs = solve_batch(
        problem,
        "sine+",
        seeds=seed_list,
        lams=lams,
        n_ants=n_ants,
        time_limit=max(stage1 * batch_share, 1e-3),
        progress=progress,
        prepared=prep,
        eps_bound=True,  # the ε rounds' ILS program: compiled once, here
        **kw,
    )
    archive = [
        _point(problem, r.routes, lams[i % len(lams)], None, r.seed, "lambda") for i, r in enumerate(runs)
    ]
    if _stop.requested():
        return archive, -1, lams
    archive += _stop.call(seed_points, problem)
    if split_end:  # the min-sum end from the tour's cut, as sine+ solves λ = 1 alone
        for s in seed_list:
            left = ENDS_SHARE * time_limit - (time.perf_counter() - t0)
            share = left / (len(seed_list) - seed_list.index(s))
            try:
                r = solve(problem, "sine+", seed=s, lam=1.0, n_ants=n_ants, time_limit=max(share, 1e-3), **kw)
            except _stop.Interrupted:
                return archive, -1, lams
            archive.append(_point(problem, r.routes, 1.0, None, s, "lambda"))
            if _stop.requested():
                return archive, -1, lams
    try:
        rounds = _eps_rounds(prep, archive, seed_list, points, t0, time_limit, kw)
    except _stop.Interrupted:  # a stop before a round's first chunk ended: the archive stands
        return archive, -1, lams
    return archive, (-1 if _stop.requested() else rounds), lams


def _eps_rounds(prep, archive: list, seed_list, points: int, t0: float, time_limit: float, kw) -> int:
    """The ε rounds (module docstring), until ``time_limit`` seconds after ``t0``; each member's
    final solution joins ``archive`` (in place). Returns the rounds run."""
    problem = prep.problem
    spec = _alg.get("sine+")
    given = {k: v for k, v in kw.items() if k in sine_plus.PlusOptions._fields}
    opt = sine_plus.parse_options({**EPS_ROUND_OPTIONS, **given})._replace(eps_bound=True)
    base = params_for(spec, {k: v for k, v in kw.items() if k in Params._fields})
    B = len(seed_list) * points
    keys = seed_keys([s for s in seed_list for _ in range(points)])
    prog = None
    done, step = 0, PROBE_STEP
    splits = [_tour_order(problem)] if EPS_SPLITS and eps_splits_apply(problem) else []
    dist = problem.instance.distance_matrix() if splits else None
    for r in range(ROUNDS):
        left = time_limit - (time.perf_counter() - t0)
        if left <= 0 and r > 0:  # the first round runs (at least one ILS round) however late
            break
        end = (time.perf_counter() - t0) + left / (ROUNDS - r)
        best_max = min(archive, key=lambda p: (p.max, p.total))
        best_tot = min(archive, key=lambda p: (p.total, p.max))
        probe = [best_max.max * (1.0 - step)] if points > 2 else []
        eps = place_eps(archive, points - 2 - len(probe))
        eps = eps + [eps[-1] if eps else np.inf] * (points - 2 - len(probe) - len(eps))
        lam_row = [0.0, 1.0] + [1.0] * (points - 2)
        eps_row = [np.inf, np.inf, *probe, *eps]
        pj = _batch_params(base, lam_row * len(seed_list), eps_row * len(seed_list))
        if prog is None:
            prog = _stop.call(sine_plus.ils_program, prep, pj, keys, opt, time_limit)
        if splits:  # each ε's cuts of the giant tours join the archive: starts within ε
            archive += _splits_for(problem, dist, archive, eps, splits, seed_list[0])
        starts = [best_max, best_tot, *([best_max] * len(probe)), *(_start_for(archive, e) for e in eps)]
        round_keys = jax.vmap(lambda k, r=r: jax.random.fold_in(k, 1000 + r))(prog.keys)
        state = _stop.call(
            sine_plus.warm_start, prep, pj, round_keys, [list(p.routes) for p in starts] * len(seed_list), opt
        )
        out = loop.run([sine_plus.ils_phase(prog, pj)], state, t0=t0, stop=stops.MaxRuntime(end))
        assert out.answer is not None  # loop.run raises where no chunk completed
        ph, snap = out.answer
        held = False
        for b in range(B):
            i = b % points
            pt = _point(
                problem,
                ph.routes(snap, b),
                lam_row[i],
                eps_row[i],
                seed_list[b // points],
                _SOURCES[min(i, 3)],
            )
            if probe and i == 2:  # a probe that did not end within its ε is kept without it
                ok = pt.max <= probe[0] * (1 + 1e-6)
                held |= ok
                pt = pt if ok else replace(pt, eps=None)
            archive.append(pt)
        if probe:  # deeper after a probe that held, shallower after one that did not
            step *= PROBE_GROW if held else PROBE_SHRINK
        done += 1
        if out.reason == "interrupted":
            break
    return done
