"""The colony algorithms (SINE and the paper's baselines) and the population searches.

Each entry is an :class:`~sine_jax.algorithms.spec.AlgorithmSpec` value: which pheromone rules
run (a :func:`~sine_jax.pheromone.base.chain`), how construction chooses (roulette wheel or
with a greedy share), whether the Christofides seed starts the best-so-far and is deposited,
and its default Params. :data:`SPECS` lists them in registry order.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..colony.construct_acs import make_construct_acs
from ..colony.construct_dl import make_construct_dl
from ..colony.types import Params, ProblemArrays
from ..local_search import hook
from ..local_search.moves import two_opt_descent
from ..objectives import tour_lengths
from ..pheromone import baselines as B
from ..pheromone import rules as R
from ..pheromone.base import Rule, chain
from ..popsearch.ga import GADriver, GAParams
from ..popsearch.sa import SADriver, SAParams
from ..search.spec import LocalSearch, Spec
from .spec import AlgorithmSpec

#: The ``local_search=`` option's device functions, handed to every colony's engine spec.
LOCAL_SEARCH = LocalSearch(improve=hook.improve_ants, polish=hook.polish_best)

#: The Params fields every colony with the shared construction reads (each algorithm's
#: ``uses`` adds its rule's own): the objective (λ, μ, the front's ε), construction's
#: exponents and backbone factor (α, β, γ, ω), evaporation ρ, deposit Q and τ0's scale.
#: tests/test_protocol.py checks each ``uses`` against the fields its compiled chunk reads.
COLONY_USES = ("lam", "mu", "eps", "alpha", "beta", "gamma", "omega", "rho", "Q", "tau0")


def _spec(
    *,
    name: str,
    rule: Rule,
    seed_best: bool = False,
    seed_deposit: bool = False,
    construct=None,
    tau_init=None,
    schedule=None,
    driver=None,
    params: type = Params,
    **kw,
) -> AlgorithmSpec:
    """An :class:`AlgorithmSpec` with its engine spec built from the given pieces."""
    engine = Spec(
        rule, seed_best, seed_deposit, construct, tau_init, schedule, driver, local_search=LOCAL_SEARCH
    )
    return AlgorithmSpec(name=name, engine=engine, params=params, **kw)


SINE = _spec(
    name="sine",
    uses=(*COLONY_USES, "kappa", "seed_weight"),
    rule=chain(R.evaporate(), R.deposit_all(backbone_boost=True)),
    defaults={},
    seed_best=True,
    seed_deposit=True,
    faithful="paper",
    doc=(
        "SINE (the paper): p_ij ∝ τ^α η^β ψ^γ with ψ = ω on MST backbone edges; "
        "τ ← (1−ρ)τ + Σ_k (Q/L_k)(1 + κ·1[(i,j) ∈ B_k]) over every ant's robot tours; "
        "best-so-far and one-off deposit seeded by the Christofides tour shortcut onto each "
        "robot's subset. Paper settings: 50 ants, 1000 iterations, α=1, β=2, ρ=0.1."
    ),
)

ACO = _spec(
    name="aco",
    uses=COLONY_USES,
    rule=chain(R.evaporate(), R.deposit_all(backbone_boost=False)),
    defaults={"gamma": 0.0, "kappa": 0.0},
    doc=(
        "Ant System (Dorigo, Maniezzo & Colorni 1996): p_ij ∝ τ^α η^β; "
        "τ ← (1−ρ)τ + Σ_k Q/L_k on every ant's tours. The paper's 'classical ACO'."
    ),
)


# ----------------------------------------------------------------------------------------------
# The paper's baselines. Formulas and sources: sine_jax/pheromone/baselines.py and
# docs/baselines.md. Every one runs on the same problem, partition (default: the angle
# partition SINE uses), λ and μ as SINE, through the same solve / solve_batch. No structural
# prior: γ = κ = 0; defaults are the paper's table (50 ants, α = 1, β = 2, ρ = 0.1) except
# where a variant's own rule fixes a knob (stated in its doc).
NO_PRIOR = {"gamma": 0.0, "kappa": 0.0}


def improve_iteration_best(tours: jax.Array, arrays: ProblemArrays, max_steps) -> jax.Array:
    """DL-ACO's second layer: replace robot ``k``'s tour of its iteration-best ant by its 2-opt
    local optimum (at most ``max_steps`` moves)."""
    _A, m, _W = tours.shape
    lengths = tour_lengths(tours, arrays)
    ib = jnp.argmin(lengths, axis=0)  # (m,)
    r = jnp.arange(m)
    best = tours[ib, r]  # (m, W)
    better = jax.vmap(two_opt_descent, in_axes=(0, 0, None))(best, arrays.dist, max_steps)
    return tours.at[ib, r].set(better)


_construct_dl = make_construct_dl(improve_iteration_best, B.layer2_start, n_colonies=2)
_tau_init_dl = B.make_tau_init_dl(n_colonies=2)

AR_ACO = _spec(
    name="ar-aco",
    uses=(*COLONY_USES, "n_rank"),
    rule=chain(R.evaporate(), B.rank_deposit()),
    defaults={**NO_PRIOR, "n_rank": 6.0},
    faithful="substitute",
    doc=(
        "AR-ACO (paper: 'Adaptive Rank-based ACO', cited liu2025high whose A*/repulsive-field "
        "rule was not found and has no meaning without obstacles) -> rank-based Ant System, "
        "AS_rank (Bullnheimer, Hartl & Strauss 1999; ACOTSP ras_update): p_ij ∝ τ^α η^β; "
        "τ ← (1−ρ)τ + Σ_{r=1}^{w−1} (w−r)·Q/L_(r)·E_(r) + w·Q/L_bs·E_bs, w = 6, ranks and "
        "best-so-far per robot."
    ),
)
DL_ACO = _spec(
    name="dl-aco",
    uses=(*COLONY_USES, "elite", "migrate", "p_best"),
    rule=B.dl_aco(),
    defaults={**NO_PRIOR, "elite": 25.0, "migrate": 20.0},
    construct=_construct_dl,
    ants=(2, 2),
    tau_init=_tau_init_dl,
    faithful="substitute",
    doc=(
        "DL-ACO (Yang et al. 2018, 'double-layer ant algorithm'; only the two-layer outline "
        "is known) -> layer 1 (t < T/2): 2 parallel sub-colonies of A/2 ants, each an elitist "
        "AS τ_c ← (1−ρ)τ_c + Σ_a Q/L_a E_a + e·Q/L_bs,c E_bs,c (e = 25), migration of the "
        "overall best (+ e·Q/L_gb) every 20 iterations; layer 2 (t ≥ T/2): one τ reset to "
        "τ_max on the best tour / τ_min elsewhere, iteration-best MMAS with the iteration-best "
        "tour improved by 2-opt. τ carries a leading colony axis (2, m, W, W)."
    ),
)
#: IE-ACO's own fields: its schedules (α, β, the ε-greedy share, entropy-controlled ρ), its
#: τ0 boost on k-nearest-neighbour edges and MMAS clipping. Its greedy share q0_t comes from
#: the ε schedule, so ``q0`` is not one of them.
IE_ACO_USES = (
    "alpha_end", "beta_end", "eps_start", "eps_end", "rho_min", "rho_max", "knn_boost", "p_best",
)  # fmt: skip

IE_ACO = _spec(
    name="ie-aco",
    uses=(*COLONY_USES, *IE_ACO_USES),
    rule=chain(R.evaporate(), B.ieaco_update()),
    defaults={
        **NO_PRIOR,
        "alpha": 1.0,
        "alpha_end": 2.0,
        "beta": 3.0,
        "beta_end": 1.0,
        "eps_start": 0.9,
        "eps_end": 0.1,
        "rho_min": 0.05,
        "rho_max": 0.2,
        "knn_boost": 1.0,
    },
    greedy=True,
    schedule=B.schedule_ieaco,
    tau_init=B.tau_init_ieaco,
    faithful="substitute",
    doc=(
        "IE-ACO (Li, Wei & Wu 2025, Sensors 25:1326; strategies confirmed, equations not "
        "retrieved; our TSP form): τ0 = Q/(ρ L_nn)(1 + c·1[kNN_10]); ε-greedy with "
        "ε_t 0.9 → 0.1 linear (greedy share q0_t = 1 − ε_t); α_t 1 → 2, β_t 3 → 1 linear; "
        "entropy-controlled ρ_t = ρ_min + (ρ_max − ρ_min)·H̄(τ) in [0.05, 0.2]; "
        "τ ← (1−ρ_t)τ + Q/L_ib E_ib + Q/L_bs E_bs, Best-Worst penalty (1−ρ_t) on the worst "
        "tour's edges not in bs, MMAS clipping."
    ),
)
SMOOTH_ACO = _spec(
    name="smooth-aco",
    uses=(*COLONY_USES, "delta", "p_best", "stall"),
    rule=chain(R.evaporate(), R.deposit_all(backbone_boost=False), B.smooth_bounds()),
    defaults={**NO_PRIOR, "stall": 50.0, "delta": 0.5},
    faithful="substitute",
    doc=(
        "Smooth ACO (cited zhu2011new; no smoothing rule found) -> Ant System with MAX–MIN "
        "bounds and pheromone-trail smoothing (Stützle & Hoos 2000): AS update, clip to "
        "[τ_min, τ_max], τ_max = A·Q/(ρ L_bs); after 50 iterations without a per-robot "
        "improvement τ ← τ + δ(τ_max − τ), δ = 0.5."
    ),
)
MMAS = _spec(
    name="mmas",
    uses=(*COLONY_USES, "p_best", "stall"),
    rule=chain(R.evaporate(), B.mmas()),
    defaults={**NO_PRIOR, "p_best": 0.05, "stall": 250.0},
    tau_init=B.tau_init_mmas,
    doc=(
        "MAX–MIN Ant System (Stützle & Hoos 2000; ACOTSP): τ ← (1−ρ)τ + Q/L_sel E_sel, sel = "
        "iteration-best, restart-best every 25th iteration; clip to τ_max = Q/(ρ L_bs), "
        "τ_min = τ_max(1 − p^(1/n))/((n/2 − 1) p^(1/n)), p = 0.05; τ0 = τ_max; restart to "
        "τ_max when the λ-branching factor < 1.00001 and no restart-best improvement for 250 "
        "iterations. Paper's ρ = 0.1 (ACOTSP default 0.02); no local search."
    ),
)
ACS = _spec(
    name="acs",
    uses=("lam", "mu", "eps", "alpha", "beta", "rho", "Q", "tau0", "q0", "xi"),
    rule=B.acs_global(),
    defaults={**NO_PRIOR, "q0": 0.9, "xi": 0.1},
    construct=make_construct_acs(B.acs_tau0),
    joint=False,
    tau_init=B.tau_init_acs,
    doc=(
        "Ant Colony System (Dorigo & Gambardella 1997; ACOTSP): with probability q0 = 0.9 "
        "j = argmax τ^α η^β, else the AS roulette; local update τ ← (1−ξ)τ + ξτ0 (ξ = 0.1, "
        "τ0 = Q/(n L_nn)) on each step's edges, all ants at once (closed form for c ants on "
        "one edge); global update on the best-so-far only, τ ← (1−ρ)τ + ρ Q/L_bs."
    ),
)


def _population(name: str, driver, params: type, doc: str, ants=(1, 1)) -> AlgorithmSpec:
    """A population search (its own driver and Params, no pheromone)."""
    return _spec(
        name=name, rule=chain(), kind=name, driver=driver, params=params, doc=doc, ants=ants, joint=False
    )


GA = _population(
    "ga",
    GADriver(),
    GAParams,
    "Genetic algorithm (standard operators; the paper gives population 50 and crossover "
    "0.8): per-robot permutation genomes, tournament k = 3, OX1 crossover p_c = 0.8, "
    "inversion mutation p_m = 0.2, elitism 2, per-robot fitness L_k; population = n_ants, "
    "one iteration = one generation.",
    ants=(GADriver().elites + 1, 1),
)
SA = _population(
    "sa",
    SADriver(),
    SAParams,
    "Simulated annealing (Kirkpatrick et al. 1983): n_ants chains, each (chain, robot) "
    "anneals its route with 2-opt and relocate moves, Metropolis acceptance, geometric "
    "cooling T_t = T0·r^(t/(T−1)), r = 1e-3, T0 from a 100-move pilot for 80 % uphill "
    "acceptance; one iteration = one temperature level of W moves.",
)

SPECS = (SINE, ACO, AR_ACO, DL_ACO, IE_ACO, SMOOTH_ACO, MMAS, ACS, GA, SA)
