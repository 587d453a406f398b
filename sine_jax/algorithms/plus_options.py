"""sine+'s static options (:class:`PlusOptions`) and the choices made from them and the
problem: the colony's share of a time limit, the ILS's scan, bounds and route width."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..local_search.ils import ILSOptions
from ..problem.problem import Problem

#: Share of ``time_limit`` sine+'s colony phase may spend where the ILS keeps hard bounds
#: (min-max, free cycles, the paper's setting); the ILS gets the rest. Measured with seed 0
#: (RESULTS.md, HISTORY.md): at 120 s over LKH-3's 8 min-max cells half gave a mean gap of
#: +1.81 % and a tenth +2.85 %.
COLONY_SHARE = 0.5
#: The same share where the ILS's bounds are soft (:func:`soft_bounds`: the min-sum panels
#: with a binding upper bound): there the ILS, not the colony, finds the answer. Measured with
#: seed 0 (ad-hoc runs, RESULTS.md): pr1002 m = 4 at 120 s 290 184 with a tenth against
#: 302 587 with half; at 30 s rat99 m = 4, lin318 m = 4, rat783 m = 8 and pr1002 m = 4 no
#: worse with a tenth.
SOFT_COLONY_SHARE = 0.1
#: The share above LARGE_TARGETS targets: there an iteration's ants are far behind the
#: Christofides seed for longer than any budget lasts. Measured on uniform-100000 with 8 free
#: cycles (λ = 1, seed 0, 2026-12-17): about 10 s per iteration, the iteration's best ant 38 %
#: above the seed at the first iteration and still 23 % above it at the fourth. The ILS gets
#: (nearly) the whole budget.
LARGE_COLONY_SHARE = 0.05
LARGE_TARGETS = 20_000


class PlusOptions(NamedTuple):
    """Static options of sine+ (hashable)."""

    n_ls: int = 0  # iteration-best ants improved by intra-route LS (0 = off: the ILS does it)
    ls_moves: int = 64  # move cap of that LS per ant and iteration
    ils_steps: int | None = None  # ILS rounds, or hgs generations (None: time_limit, or default_ils_steps)
    ils_moves: int = 400  # move cap of each full LS
    kick: int = 4  # random relocations per perturbation
    kick_cross: int = 8  # longest segment of the cross-exchange kick between robots (0 = off)
    # None = automatic (:func:`ils_options`):
    soft: bool | None = None  # soft upper size bounds in the ILS (HGS's penalised capacity)
    active: int | None = None  # nodes the ILS's LS scans per trip (don't-look bits; 0 = every node)
    sweep: bool | None = None  # with ``active``: each LS ends with a sweep through every node
    or3: bool | None = None  # the ILS's LS also makes 3-opt moves inside a route (:func:`ils_options`)
    accept: float | None = None  # ILS rounds kick results up to this share above the best (0: the best)
    colony_share: float | None = None  # share of time_limit the colony may spend (:func:`colony_share`)
    search: str = "ils"  # the phase after the colony: "ils" (iterated LS) or "hgs" (a population)
    pop_size: int = 12  # search="hgs": members kept after each generation
    children: int = 4  # search="hgs": offspring per generation (made at once)
    # the ILS keeps each run's routes within its Params.eps (the front's ε-constraint; None:
    # where some run of the batch has a finite eps)
    eps_bound: bool | None = None
    # the ILS's LS may run past the range limits (a robot's range, or its ε) at an adaptive
    # price and then repairs (HGS's penalised duration); off unless asked for. Measured once
    # (sj.front(soft_range=True), T = the stored peer wall time, K = 8, seed 0, against the
    # stored peer front of benchmarks/front.jsonl.gz, idle machine, 2026-12-25): HV ours/peer
    # lin318-5s-b 0.8994 -> 1.0526, pr1002-10s 0.9386 -> 0.8340 — mixed, so not a default
    soft_range: bool | None = None


#: The searches after the colony (``PlusOptions.search``).
SEARCHES = ("ils", "hgs")
_SWITCHES = (
    "soft",
    "sweep",
    "or3",
    "eps_bound",
    "soft_range",
)  # the options that are True, False or None (automatic)
#: The options that are fractions: (lower test, upper test, the interval in words).
_SHARES = {
    "accept": (lambda v: v >= 0, lambda v: v < 1, "[0, 1)"),
    "colony_share": (lambda v: v > 0, lambda v: v <= 1, "(0, 1]"),
}


def parse_options(opts: dict) -> PlusOptions:
    """:class:`PlusOptions` from keywords (``ValueError`` naming a bad one)."""
    for k, v in opts.items():
        if k not in PlusOptions._fields:
            raise ValueError(f"{k}: unknown sine+ option; known: {', '.join(PlusOptions._fields)}")
        if k in ("ils_steps", "active", "accept", "colony_share") and v is None:
            continue
        if k == "search":
            if v not in SEARCHES:
                raise ValueError(f"search: must be one of {', '.join(SEARCHES)}, got {v!r}")
            continue
        if k in _SHARES:
            lo_ok, hi_ok, text = _SHARES[k]
            real = not isinstance(v, bool) and isinstance(v, (int, float, np.number))
            if not (real and lo_ok(v) and hi_ok(v)):
                raise ValueError(f"{k}: must be a number in {text}, got {v!r}")
            continue
        if k in _SWITCHES:
            if v is not None and not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"{k}: must be True, False or None (automatic), got {v!r}")
            continue
        lo = 0 if k in ("kick", "kick_cross", "active") else 1
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{k}: must be an integer >= {lo}, got {v!r}")

    def cast(k, v):
        if v is None or k == "search":
            return v
        return bool(v) if k in _SWITCHES else float(v) if k in _SHARES else int(v)

    return PlusOptions()._replace(**{k: cast(k, v) for k, v in opts.items()})


def default_ils_steps(problem: Problem) -> int:
    """ILS rounds of sine+ without a time limit: ``n_targets / 2``, at least 100, at most 1000."""
    return int(np.clip(problem.n_targets // 2, 100, 1000))


#: Nodes the ILS's local search scans per trip with soft bounds (don't-look bits).
ACTIVE = 32
#: Above this many LS nodes the ILS scans don't-look bits whatever the bounds, LARGE_ACTIVE
#: nodes per trip: a full scan costs O(N·K) per move, which at 100 000 targets leaves a few
#: moves per second (the min-max reason for full scans below does not weigh there).
LARGE_LS_NODES = 20_000
LARGE_ACTIVE = 256

#: With soft bounds, each ILS round kicks the latest result within this share above the best
#: (record-to-record travel), not the best itself: on four routes of 250 targets a pure descent
#: stalls in one deep local optimum. Ad-hoc runs (30 s, seed 0, not a benchmark) on the PyVRP
#: panel's pr1002 with 4 robots at a shared depot: 305 054 with 0, 301 063 with 0.003, 295 441
#: with 0.01, 299 312 with 0.02, 306 715 with 0.04; rat783 with 8 robots 11 619 with 0, 11 429
#: with 0.01. On min-max it was mixed (60 s: lin318 m = 3 +0.45 → +0.99 %, rat783 m = 10
#: +5.33 → +3.02 % over LKH-3), so hard-bounded problems keep the pure descent.
RECORD_DEVIATION = 0.01


def soft_bounds(problem: Problem, opt: PlusOptions) -> bool:
    """Whether the ILS treats the upper size bounds as soft (``opt.soft``; automatic: where
    one can bind — it is below what the other robots' lower bounds leave — and the bounds
    leave room, wider than the paper's ⌊n/m⌋..⌈n/m⌉)."""
    if opt.soft is not None:
        return bool(opt.soft)
    lo, hi = problem.bounds
    return bool((hi < _room(problem)).any()) and int((hi - lo).max()) > 1


def colony_share(problem: Problem, opt: PlusOptions | None) -> float:
    """The share of ``time_limit`` the colony phase may spend (``opt.colony_share``;
    automatic: :data:`LARGE_COLONY_SHARE` above :data:`LARGE_TARGETS` targets, else
    :data:`SOFT_COLONY_SHARE` where the ILS's bounds are soft, else :data:`COLONY_SHARE`)."""
    opt = PlusOptions() if opt is None else opt
    if opt.colony_share is not None:
        return opt.colony_share
    if problem.n_targets > LARGE_TARGETS:
        return LARGE_COLONY_SHARE
    return SOFT_COLONY_SHARE if soft_bounds(problem, opt) else COLONY_SHARE


def _room(problem: Problem) -> np.ndarray:
    """``(m,)`` the most targets each robot can hold: what the others' lower bounds leave."""
    lo = problem.bounds[0]
    return problem.n_targets - (lo.sum() - lo)


def ils_options(
    problem: Problem, opt: PlusOptions, n_nodes: int | None = None, timed: bool = False
) -> ILSOptions:
    """The ILS's static options, the automatic ones chosen from the problem (and ``n_nodes``,
    the LS form's node count, when known).

    Above :data:`LARGE_LS_NODES` LS nodes the local search scans :data:`LARGE_ACTIVE` dirty
    nodes per trip (don't-look bits, whatever the bounds). Below, with soft bounds
    (:func:`soft_bounds`) and more than ``4 · ACTIVE`` LS nodes the local
    search scans :data:`ACTIVE` dirty nodes per trip and ends when none is left (no final
    sweep); otherwise it scans every node on every trip (on small problems a full scan is
    cheap, and the don't-look search's program costs about 2 s more to compile cold). With
    soft bounds the ILS also accepts results up to :data:`RECORD_DEVIATION` above the best.
    Where it scans every node (hard bounds, up to :data:`LARGE_LS_NODES`) and runs a fixed
    number of rounds (not ``timed``: no time limit, or ``ils_steps`` given), its local search
    also makes 3-opt moves inside a route at its local optima (``or3``): in the paper's setting
    at seed 0 that turned d1291 with 2 robots from 54 125 to 53 450 and was never worse on the
    eight other cells with 2–4 robots tried; under a time limit its scans cost rounds (LKH-3's
    rat783 with 10 robots at 120 s: 1 336.77 with it, 1 317.42 without; pcb1173 with 5:
    12 596.22 and 12 563.50).

    Measured once (an ad-hoc script, not a benchmark of ``benchmarks/``) on rat783 with 8
    robots at a shared depot (≤ 98 targets each, λ = 1,
    300 rounds after one colony iteration; seed 0): full scans with hard bounds 12 453.5 in
    12.2 s, don't-look bits with hard bounds 12 189.9 in 7.2 s, with soft bounds and a sweep
    12 207.7 in 22.8 s, soft without the sweep 12 104.0 in 4.2 s. On min-max (lin318, 3
    robots, λ = 0, 600 rounds) don't-look bits lose: full 16 027 in 12.8 s, with a sweep
    16 176 in 11.8 s, without 16 886 in 4.5 s — gains there move with the longest route,
    which marks no node dirty."""
    soft = soft_bounds(problem, opt)
    large = n_nodes is None or n_nodes > 4 * ACTIVE
    auto = ACTIVE if soft and large else 0
    if n_nodes is not None and n_nodes > LARGE_LS_NODES:
        auto = LARGE_ACTIVE
    active = auto if opt.active is None else opt.active
    sweep = (not soft) if opt.sweep is None else opt.sweep
    accept = (RECORD_DEVIATION if soft else 0.0) if opt.accept is None else opt.accept
    or3 = (not soft and active == 0 and not timed) if opt.or3 is None else opt.or3
    soft_range = bool(opt.soft_range)
    return ILSOptions(opt.ils_moves, opt.kick, opt.kick_cross, soft, active, sweep, accept, or3, soft_range)


def route_width(problem: Problem, soft: bool = False) -> int:
    """Entries per route in the ILS's LS form: the largest size the bounds allow (targets),
    plus the depot copy (the ILS rounds it up by :func:`sine_jax.layout.bucket` with a
    bucketed layout). With soft bounds a route may hold a tenth more (at least 2), within
    what the other robots' lower bounds leave."""
    top = int(np.max(problem.bounds[1]))
    if soft:
        top = min(top + max(2, -(-top // 10)), int(_room(problem).min()))
    return top + int(problem.mode != "free")
