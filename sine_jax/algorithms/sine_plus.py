"""``sine+``: SINE's structural prior, pushed well past the paper — a driver with two phases.

Pipeline (everything after the host priors runs on device, ``vmap``-ed over seeds × λ):

1. **Partition + priors (host).** Capacity-balanced k-means partition (within the problem's
   size bounds), the MST backbone ``T*`` for ψ and κ, and the Christofides tour shortcut onto
   every subset as the seed solution — as in SINE.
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
between them: the colony stops once half of it is spent, the ILS runs until it is spent.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..colony.engine import Spec
from ..colony.types import Params
from ..layout import Prepared, prepare
from ..local_search.core import local_search
from ..local_search.form import flat_targets, slot_ls_arrays
from ..local_search.ils import ILSOptions, ils_chunk, ils_init, to_flat, to_local
from ..objectives import device_objective, tour_lengths
from ..pheromone import rules as R
from ..pheromone.base import chain
from ..problem.problem import Problem
from .spec import AlgorithmSpec, Phase

N_CAND_LS = 10


class PlusOptions(NamedTuple):
    """Static options of sine+ (hashable)."""

    n_ls: int = 0  # iteration-best ants improved by intra-route LS (0 = off: the ILS does it)
    ls_moves: int = 64  # move cap of that LS per ant and iteration
    ils_steps: int = 100  # iterated-local-search rounds after the colony
    ils_moves: int = 400  # move cap of each full LS
    kick: int = 4  # random relocations per perturbation
    kick_cross: int = 8  # longest segment of the cross-exchange kick between robots (0 = off)


def parse_options(opts: dict) -> PlusOptions:
    """:class:`PlusOptions` from keywords (``ValueError`` naming a bad one)."""
    for k, v in opts.items():
        if k not in PlusOptions._fields:
            raise ValueError(f"{k}: unknown sine+ option; known: {', '.join(PlusOptions._fields)}")
        lo = 0 if k in ("kick", "kick_cross") else 1
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{k}: must be an integer >= {lo}, got {v!r}")
    return PlusOptions()._replace(**{k: int(v) for k, v in opts.items()})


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
        return tours, lengths, device_objective(lengths, params)


_ENGINE = Spec(rule=plus_rule(), seed_best=True, seed_deposit=True)


def engine_for(opt: PlusOptions) -> Spec:
    """sine+'s engine spec under ``opt`` (the improve hook carries ``n_ls`` / ``ls_moves``)."""
    return _ENGINE._replace(improve=PlusImprove(opt.n_ls, opt.ls_moves))


def prepare_plus(
    problem: Problem, n_ants: int, partition="kmeans", candidates="auto", seed: int = 0, chunk: int = 25
) -> Prepared:
    """Host priors + block arrays (as SINE) + the flat-slot LS arrays in ``arrays.ls``."""
    prep = prepare(problem, n_ants, partition, candidates, seed=seed, chunk=chunk)
    lay = prep.layout
    flat = lay.members.reshape(-1)
    # one block: the ILS moves targets between robots (a route must fit its W slots)
    ls = slot_ls_arrays(
        problem, flat, flat_targets(lay), n_cand=N_CAND_LS, max_route=lay.width - int(lay.has_depot)
    )
    return replace(prep, arrays=prep.arrays._replace(ls=ls))


@partial(jax.jit, static_argnames=("width",))
def _ils_init_b(keys, tours, ls, params, width):
    return jax.vmap(lambda k, t, p: ils_init(k, t, ls, p.lam, width))(keys, tours, params)


@partial(jax.jit, static_argnames=("has_depot", "opt", "length"), donate_argnums=(0,))
def _ils_b(st, ls, params, n_steps, has_depot, opt, length):
    return jax.vmap(lambda s, p: ils_chunk(s, ls, p.lam, n_steps, has_depot, opt, length))(st, params)


def phases(prep: Prepared, params, keys, opt: PlusOptions) -> list[Phase]:
    """The ILS phase after the colony (batched over ``params`` / ``keys``)."""
    ls, cfg = prep.arrays.ls, prep.cfg
    members = prep.layout.members.reshape(-1)
    depots = Problem.depot_list(prep.problem.depots)
    iopt = ILSOptions(opt.ils_moves, opt.kick, opt.kick_cross)
    length = max(1, min(10, opt.ils_steps))
    n_steps = jnp.int32(opt.ils_steps)

    def start(colony):
        ils_keys = jax.vmap(lambda k: jax.random.fold_in(k, 7919))(keys)
        return _ils_init_b(ils_keys, colony.best_tours, ls, params, cfg.width)

    def run(st):
        st, hs = _ils_b(st, ls, params, n_steps, cfg.has_depot, iopt, length)
        return st, np.asarray(hs)

    def routes(st, b):
        r, c = np.asarray(st.best_routes[b]), np.asarray(st.best_cnt[b])
        out = []
        for k in range(prep.problem.n_robots):
            g = members[r[k, : c[k]]]
            out.append(g[~np.isin(g, depots)].astype(np.int64))
        return out

    return [
        Phase(
            run=run,
            budget=opt.ils_steps,
            length=length,
            routes=routes,
            best=lambda s: s.best_routes,
            start=start,
            history="ils_best",
        )
    ]


SPEC = AlgorithmSpec(
    name="sine+",
    engine=_ENGINE,
    params=Params,
    defaults={"elite": 5.0},
    faithful="ours",
    partition="kmeans",
    chunk=25,
    options=PlusOptions,
    prepare=prepare_plus,
    phases=phases,
    engine_for=engine_for,
    doc=(
        "sine+ (ours): SINE's ψ/κ backbone prior and Christofides seed on a balanced k-means "
        "partition; colony with elitist deposit (elite·Q/L_bs) and intra-route LS on the "
        "iteration's best ants; then iterated local search over the whole team (2-opt, "
        "relocate, swap between robots) under J(λ) and the size bounds; each ILS round kicks with a "
        "double bridge, random relocations and a cross-exchange of segments between robots "
        "(the move that changes the allocation when lo = hi). Extra keywords: "
        + ", ".join(PlusOptions._fields)
        + "."
    ),
)
