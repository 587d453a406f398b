"""``sine+``: SINE's structural prior, pushed well past the paper — a driver with two phases.

Pipeline (everything after the host priors runs on device, ``vmap``-ed over seeds × λ):

1. **Partition + priors (host).** Capacity-balanced k-means partition (within the problem's
   size bounds) and the MST backbone ``T*`` for ψ and κ, as in SINE; the seed solution is a
   Christofides tour of each subset (SINE shortcuts the tour of all nodes onto every subset:
   ``layout.prepare(seed_tours=...)``).
2. **Colony phase.** The colony engine with SINE's construction ``p ∝ τ^α η^β ψ^γ`` and its
   backbone deposit, plus an elitist deposit on the best-so-far (weight ``elite``), and each
   iteration's best ``n_ls`` ants improved by intra-route 2-opt / relocate before they deposit
   (the MMAS + local search recipe of Stützle & Hoos 2000): the engine's ``improve`` hook.
3. **ILS phase.** The best colony solution is handed to an iterated local search over the
   whole team (:mod:`sine_jax.local_search.ils`): 2-opt and relocate inside routes, relocate
   and swap between robots, all scored by ``J(λ)`` (the max term included), within the size
   bounds. This is what lets λ change the allocation, not only the score.

The colony works in SINE's block layout; the LS in the "flat slot" form (node id ``k·W + s``
= slot ``s`` of block ``k``), so the colony's tours enter the LS without copies. Both phases
run in the solver's one loop (:func:`sine_jax.solver.loop.run`), which shares ``time_limit``
between them: the colony stops once its share of it is spent (:func:`colony_share`: half, or a
tenth where the ILS's size bounds are soft), the ILS runs until it is spent.

``search="hgs"`` replaces the ILS phase by an HGS-style population search
(:mod:`sine_jax.local_search.population`); it loses to the ILS at equal time on a CPU
(benchmarks/RESULTS.md), so the ILS is the default.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..colony.types import Params
from ..layout import Prepared, check_memory, ls_options, nearest_slots, point_distances, prepare, use_points
from ..local_search.core import local_search
from ..local_search.form import flat_ends, flat_targets, slot_ls_arrays
from ..local_search.ils import to_flat, to_local
from ..metric import PointDistances
from ..objectives import device_objective, tour_lengths
from ..pheromone import rules as R
from ..pheromone.base import chain
from ..problem.constraints import (
    PAYLOAD_FIELDS,
    PRIZE_FIELDS,
    SKILL_FIELDS,
    general_payload,
    refuse_unsupported,
)
from ..problem.problem import Problem
from ..search.spec import Spec
from .colonies import COLONY_USES, LOCAL_SEARCH

# The options and the phases live in their own modules; their names stay sine+'s.
from .plus_options import ACTIVE as ACTIVE
from .plus_options import COLONY_SHARE as COLONY_SHARE
from .plus_options import LARGE_ACTIVE as LARGE_ACTIVE
from .plus_options import LARGE_COLONY_SHARE as LARGE_COLONY_SHARE
from .plus_options import LARGE_LS_NODES as LARGE_LS_NODES
from .plus_options import LARGE_TARGETS as LARGE_TARGETS
from .plus_options import RECORD_DEVIATION as RECORD_DEVIATION
from .plus_options import SEARCHES as SEARCHES
from .plus_options import SOFT_COLONY_SHARE as SOFT_COLONY_SHARE
from .plus_options import PlusOptions as PlusOptions
from .plus_options import colony_share as colony_share
from .plus_options import default_ils_steps as default_ils_steps
from .plus_options import ils_options as ils_options
from .plus_options import parse_options as parse_options
from .plus_options import route_width as route_width
from .plus_options import soft_bounds as soft_bounds
from .plus_phases import ILSProgram as ILSProgram
from .plus_phases import eps_bound as eps_bound
from .plus_phases import ils_phase as ils_phase
from .plus_phases import ils_program as ils_program
from .plus_phases import ils_route_width as ils_route_width
from .plus_phases import phases as phases
from .plus_phases import pop_options as pop_options
from .plus_phases import warm_start as warm_start
from .spec import AlgorithmSpec, Phase

N_CAND_LS = 10


def plus_rule():
    """SINE's evaporation and backbone deposit + elitist deposit ``elite·Q/L_bs`` on the
    best-so-far (Dorigo's EAS term)."""
    return chain(R.evaporate(), R.deposit_all(backbone_boost=True), R.deposit_best())


class PlusImprove(NamedTuple):
    """The engine's ``improve`` hook: intra-route LS on the iteration's best ``n_ls`` ants in
    the flat-slot form over ``arrays.ls`` (a hashable value, so equal options share one
    compiled chunk)."""

    n_ls: int
    moves: int

    def __call__(self, tours, lengths, obj, arrays, params, cfg):
        if self.n_ls <= 0:
            return tours, lengths, obj
        W = cfg.width
        top = jnp.argsort(obj)[: self.n_ls]

        def improve(t):
            r, c = to_flat(t, W)
            s = local_search(r, c, arrays.ls, params.lam, cfg.has_depot, inter=False, max_moves=self.moves)
            return to_local(s.routes, W)

        better = jax.vmap(improve)(tours[top])
        tours = tours.at[top].set(better)
        lengths = lengths.at[top].set(tour_lengths(better, arrays))
        return tours, lengths, device_objective(lengths, params, arrays.limit)


_ENGINE = Spec(rule=plus_rule(), seed_best=True, seed_deposit=True, local_search=LOCAL_SEARCH)


def engine_for(opt: PlusOptions) -> Spec:
    """sine+'s engine spec under ``opt`` (the improve hook carries ``n_ls`` / ``ls_moves``)."""
    return _ENGINE._replace(improve=PlusImprove(opt.n_ls, opt.ls_moves))


def prepare_plus(
    problem: Problem, n_ants: int, partition="kmeans", candidates="auto", seed: int = 0, chunk: int = 25
) -> Prepared:
    """Host priors + block arrays (as SINE) + the flat-slot LS arrays in ``arrays.ls``.

    The ILS moves targets between robots within the problem's size bounds only: a route may
    grow past the colony's block width (:func:`route_width`)."""
    # own-block seed tours where the ILS keeps hard bounds (min-max, the paper's setting); where an
    # upper bound binds (soft bounds) the restricted tour stays: on PyVRP's pr1002 with 4 robots
    # at 120 s it gave 290 184 against 299 020
    seeds = "restricted" if soft_bounds(problem, PlusOptions()) else "auto"
    prep = prepare(problem, n_ants, partition, candidates, seed=seed, chunk=chunk, seed_tours=seeds)
    lay = prep.layout
    flat = lay.members.reshape(-1)
    # the ILS's distances from coordinates where an N × N matrix would be large (use_points)
    ls_points = use_points(problem, flat.size**2)
    on_points = isinstance(prep.arrays.dist, PointDistances)
    check_memory(
        problem,
        lay.width,
        n_ants=n_ants,
        ls_nodes=flat.size,
        n_cand=prep.cfg.n_cand * prep.cfg.sparse,
        points=on_points,
        ls_points=ls_points,
    )
    slots = lay.members.shape[0] * (lay.width - int(lay.has_depot))  # target slots (one block)
    pts = (point_distances(problem, flat, 1.0), nearest_slots(problem, flat)) if ls_points else None
    ls = slot_ls_arrays(
        problem, flat, flat_targets(lay), n_cand=N_CAND_LS, capacity=slots, end_of=flat_ends(lay), points=pts
    )
    return replace(prep, arrays=prep.arrays._replace(ls=ls))


#: Largest problem whose default partition may be the cut of the Christofides tour: the cut
#: reads a dense n × n matrix and its dynamic program costs m · n · (hi − lo) steps (at 10 000
#: targets and 8 robots, 26 s; at 20 000, 133 s: measured 2026-12-17).
SPLIT_MAX_TARGETS = 5000


def choose_partition(problem: Problem, lams) -> str:
    """sine+'s default partition, from the problem and the run's λ values.

    ``"split"`` — the Christofides tour cut into the routes of least total — where the total
    dominates J (every λ at or above ``1 / (m + 1)``: ``λ·Σ ≈ λ·m·max`` outweighs
    ``(1 − λ)·max``) and the robots' sizes may differ (free cycles or one shared depot, bounds
    wider than one target). Balanced k-means otherwise: per-robot depots (a cut of one tour
    ignores where each robot starts), sizes fixed to ⌊n/m⌋..⌈n/m⌉ (the paper's setting: a cut
    has nothing to choose), min-max (its ILS balances the routes from the compact k-means
    parts better than from the cut — measured on lin318, m = 3, λ = 0, 60 s: k-means +0.55 %,
    split-max +2.45 % over LKH-3; benchmarks/RESULTS.md), or a λ sweep across the threshold.
    Measured at λ = 1, 30 s (bounds 1 … ⌈n/m⌉, shared depot, m = 4): lin318 split 50 645 vs
    k-means 52 213; rat99 1 736.5 vs 1 750.5. Robot speeds, a range or demands that differ: k-means (its sizes
    follow the speeds: :func:`~sine_jax.priors.partitions.balanced_sizes`). Above
    :data:`SPLIT_MAX_TARGETS` targets: k-means.
    """
    lo, hi = problem.bounds
    if problem.mode == "per_robot" or int((hi - lo).max()) <= 1:
        return "kmeans"
    if problem.n_targets > SPLIT_MAX_TARGETS:
        return "kmeans"  # the cut's dense matrix and its O(m·n·w) dynamic program do not scale
    if problem.speeds is not None or problem.max_length is not None:
        return "kmeans"  # the cut prices routes by length alone: k-means' sizes follow the speeds
    if general_payload(problem):
        return "kmeans"  # the cut counts targets, not their demands (k-means' labels are repaired)
    edge = 1.0 / (problem.n_robots + 1)
    return "split" if all(lam >= edge for lam in lams) else "kmeans"


@dataclass(frozen=True, eq=False)
class PlusAlgorithm(AlgorithmSpec):
    """sine+ as one algorithm object: the registry's :class:`AlgorithmSpec` with its own
    options (:class:`PlusOptions`, :func:`parse_options`), preparation (:func:`prepare_plus`),
    engine spec (:func:`engine_for`), later phases (:func:`phases`: the ILS or HGS phase) and
    time split (:func:`colony_share`)."""

    @property
    def options(self) -> type[PlusOptions]:
        """:class:`PlusOptions`."""
        return PlusOptions

    def parse_options(self, kw: dict, local_search=None) -> PlusOptions:
        """:class:`PlusOptions` from ``kw``; the ``local_search`` option maps onto its
        per-iteration LS (``n_ls``, ``ls_moves``; the ILS always moves between robots)."""
        ls = ls_options(local_search)
        if ls is not None:
            kw = {"n_ls": ls["ants"], "ls_moves": ls["moves"], **kw}
        return parse_options(kw)

    def prepare(
        self, problem, n_ants, partition, candidates, *, seed, chunk, local_search=None, prepared=None
    ) -> Prepared:
        """``prepared`` (which must be :func:`prepare_plus`'s), or :func:`prepare_plus`'s arrays
        (the ``local_search`` option is one of :class:`PlusOptions`: :meth:`parse_options`)."""
        handles = (*SKILL_FIELDS, *PAYLOAD_FIELDS, *PRIZE_FIELDS)
        refuse_unsupported(problem if prepared is None else prepared.problem, self.name, handles)
        if prepared is not None and prepared.arrays.ls is None:
            raise ValueError(f"prepared: {self.name!r} needs its own preparation (sine_plus.prepare_plus)")
        return prepared or prepare_plus(problem, n_ants, partition, candidates, seed=seed, chunk=chunk)

    def engine_for(self, opt: PlusOptions) -> Spec:
        return engine_for(opt)

    def phases(self, prep, params, keys, opt: PlusOptions, time_limit: float | None) -> list[Phase]:
        return phases(prep, params, keys, opt, time_limit)

    def colony_share(self, problem, opt: PlusOptions) -> float:
        return colony_share(problem, opt)


SPEC = PlusAlgorithm(
    name="sine+",
    engine=_ENGINE,
    params=Params,
    defaults={"elite": 5.0},
    uses=(*COLONY_USES, "kappa", "seed_weight", "elite"),
    faithful="ours",
    partition=choose_partition,
    chunk=25,
    doc=(
        "sine+ (ours): SINE's ψ/κ backbone prior and Christofides seed on a partition chosen "
        "from the problem (the Christofides tour cut for least total where the total dominates J "
        "and sizes may differ, balanced k-means otherwise); colony with elitist deposit "
        "(elite·Q/L_bs) and intra-route LS on the "
        "iteration's best ants; then iterated local search over the whole team (2-opt, "
        "relocate, swap between robots) under J(λ) and the size bounds; each ILS round kicks with a "
        "double bridge, random relocations and a cross-exchange of segments between robots "
        "(the move that changes the allocation when lo = hi). Extra keywords: "
        + ", ".join(PlusOptions._fields)
        + "."
    ),
)
