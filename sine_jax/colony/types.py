"""Static config, tunable Params and evolving State of a partitioned colony.

Layout ("local block" representation). With a fixed partition robot ``k`` only ever moves
inside its own subset ``V_k`` (plus its depot), so everything the colony needs lives in ``m``
blocks of width ``W``: local slot ``s < size_k`` is target ``members[k, s]``; slots
``size_k .. S-1`` are padding; with depots, slot ``W-1 = S`` is robot ``k``'s depot. Pheromone
on edges between different subsets is never read, so storing ``τ`` per block is exactly the
paper's ``(n, n)`` matrix restricted to the edges that matter, at ``m·W²`` instead of ``n²``
memory.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import numpy as np

from .._ranges import Range, check_fields
from ..objectives import check_lam_mu


@dataclass(frozen=True)
class ColonyConfig:
    """Static sizes and switches (hashable; a change recompiles).

    Attributes:
      n_ants: ants per iteration (each builds all ``m`` robot tours of one solution).
      n_robots: ``m``.
      width: ``W``, slots per robot block (``S`` target slots + 1 depot slot when
        ``has_depot``; ``prepare`` rounds it up by :func:`sine_jax.layout.bucket`, so ``S``
        may exceed the largest block, the extra slots being padding).
      has_depot: tours start and end at a depot slot (``W-1``).
      n_cand: candidate-list length ``K``; 0 means dense construction.
      chunk: iterations per compiled ``lax.scan`` chunk.
      greedy: compile in the greedy choice with probability ``Params.q0`` (ACS, IE-ACO).
      joint: joint allocation (``partition="joint"``): each block holds all targets and the
        ants allocate them while they build (:mod:`sine_jax.colony.construct_joint`).
      ls_ants: ``local_search=``: the iteration's best ``ls_ants`` solutions (and the
        best-so-far) get a local search every iteration (:mod:`sine_jax.local_search.hook`);
        0 = off. ls_moves: move cap of each of those searches. ls_inter: moves between
        robots too (joint allocation only).
      lockstep: set by ``solve_batch`` for its ``vmap``-ed runs (see
        :func:`sine_jax.search.scan.masked_scan`).
      sparse: the sparse layout (with candidates, ``n_cand > 0``): τ, log η and the backbone
        are held only on each slot's ``n_cand`` candidate edges, ``(m, W, n_cand)``, entry
        ``(k, s, j)`` being edge ``(s, cand[k, s, j])``; the logits are computed only there and
        the stuck fallback reads the distances. Construction reads nothing else, so a sparse run
        gives exactly the tours of a dense one with the same candidates
        (:func:`sine_jax.layout.prepare`'s ``sparse``).
      kernel: the construction's kernel form (rows settled one at a time, no scatter), for
        loops XLA compiles into one CPU kernel: ``prepare`` sets it where they are
        (:func:`sine_jax.colony.construct.small_loops`); the tours are those of the vector form.
    """

    n_ants: int
    n_robots: int
    width: int
    has_depot: bool
    n_cand: int = 0
    chunk: int = 50
    greedy: bool = False  # pseudo-random-proportional rule (Params.q0) compiled in
    joint: bool = False  # every block holds all targets; construction allocates (construct_joint)
    ls_ants: int = 0  # local_search=: solutions improved per iteration (0 = off)
    ls_moves: int = 100  # move cap per local search
    ls_inter: bool = False  # moves between robots (joint allocation)
    lockstep: bool = False  # a vmap-ed batch whose runs advance together (search.masked_scan)
    sparse: bool = False  # τ, log η, backbone on the candidate entries only, (m, W, n_cand)
    kernel: bool = False  # the kernel form of the candidate step (colony.construct.small_loops)

    @property
    def n_steps(self) -> int:
        """Construction steps after the start slot."""
        return self.width - 1


#: Range of every colony Params field but λ and μ (:func:`sine_jax.objectives.check_lam_mu`):
#: ``(low, high, low open, high open)`` (:data:`sine_jax._ranges.Range`). Q and τ0 stay inside
#: float32's normal range (a τ0 or Q of 0, or one that underflows, makes every logit −∞ and
#: the colony emits infeasible tours).
PARAM_RANGES: dict[str, Range] = {
    **dict.fromkeys(
        ("alpha", "beta", "gamma", "kappa", "seed_weight", "elite", "n_rank", "delta", "stall"),
        (0.0, np.inf, False, True),
    ),
    **dict.fromkeys(("migrate", "knn_boost", "alpha_end", "beta_end"), (0.0, np.inf, False, True)),
    "omega": (0.0, np.inf, True, True),
    **dict.fromkeys(("Q", "tau0"), (1e-30, 1e30, False, False)),
    **dict.fromkeys(("rho", "rho_min", "rho_max"), (0.0, 1.0, True, False)),
    **dict.fromkeys(("q0", "xi", "p_best", "eps_start", "eps_end"), (0.0, 1.0, False, False)),
    "eps": (0.0, np.inf, True, False),  # the ε-constraint: inf (none) allowed
}


class Params(NamedTuple):
    """Tunable numbers of the colonies (a pytree of scalars: vmap over any of them without
    recompiling). GA and SA have their own (:mod:`sine_jax.popsearch`).

    Defaults are the paper's Table of parameters (α = 1, β = 2, ρ = 0.1) and our documented
    choices for what it leaves open (γ, ω, κ, Q, τ0 scale): see README "faithfulness".
    """

    alpha: jax.Array | float = 1.0  # pheromone exponent α
    beta: jax.Array | float = 2.0  # visibility exponent β (η = 1/d)
    gamma: jax.Array | float = 1.0  # structural-prior exponent γ (ψ^γ)
    omega: jax.Array | float = 2.0  # ψ_ij = ω on MST backbone edges, 1 elsewhere
    rho: jax.Array | float = 0.1  # evaporation rate ρ
    Q: jax.Array | float = 1.0  # deposit scale Q
    kappa: jax.Array | float = 1.0  # backbone deposit boost κ: (Q/L_k)(1 + κ·1[e ∈ B_k])
    tau0: jax.Array | float = 1.0  # initial pheromone scale: τ0_k = tau0 · n_ants·Q / L_seed,k
    seed_weight: jax.Array | float = 1.0  # one-off deposit of the Christofides seed (0 = off)
    lam: jax.Array | float = 0.5  # λ of J = λ·Σ L + (1−λ)·max L
    mu: jax.Array | float = 0.0  # μ (overlap penalty; structurally 0 for partitioned tours)
    # Knobs of the colony baselines (unused by SINE's rule chain; see sine_jax.algorithms).
    q0: jax.Array | float = 0.0  # pseudo-random-proportional greedy probability (ACS, IE-ACO)
    xi: jax.Array | float = 0.1  # ACS local evaporation
    n_rank: jax.Array | float = 6.0  # AS_rank w
    elite: jax.Array | float = 0.0  # elitist weight e on the best-so-far tour
    delta: jax.Array | float = 0.5  # trail-smoothing strength
    p_best: jax.Array | float = 0.05  # MMAS: probability of building the best tour at convergence
    stall: jax.Array | float = 50.0  # iterations without improvement before smoothing / restart
    eps_start: jax.Array | float = 0.9  # IE-ACO ε-greedy: exploration share ε at t = 0 ...
    eps_end: jax.Array | float = 0.1  # ... decaying linearly to this at the last iteration
    alpha_end: jax.Array | float = 1.0  # scheduled α: α_t = α + (alpha_end − α)·t/(T−1)
    beta_end: jax.Array | float = 2.0  # scheduled β: β_t = β + (beta_end − β)·t/(T−1)
    rho_min: jax.Array | float = 0.05  # entropy-controlled evaporation ρ_t ∈ [rho_min, rho_max]
    rho_max: jax.Array | float = 0.2
    knn_boost: jax.Array | float = 1.0  # IE-ACO initial τ factor (1 + c) on k-nearest-neighbour edges
    migrate: jax.Array | float = 20.0  # DL-ACO: iterations between migrations of the best tour
    # The ε-constraint of the trade-off front (sine_jax.front): most time per route, searched
    # for as a range (objectives.device_objective's penalty; sine+'s ILS keeps routes within
    # it lexicographically). inf: none. Not the ε-greedy shares eps_start / eps_end above.
    eps: jax.Array | float = float("inf")

    def checked(self) -> Params:
        """These Params, every field validated on the host: λ and μ by
        :func:`~sine_jax.objectives.check_lam_mu`, the others against :data:`PARAM_RANGES`
        (``ValueError`` naming the field and the value)."""
        check_lam_mu(self.lam, self.mu)
        check_fields(self, PARAM_RANGES)
        return self


class ProblemArrays(NamedTuple):
    """Device arrays of one prepared problem (built on the host by :func:`sine_jax.layout.prepare`)."""

    dist: Any  # (m, W, W) float32 local legs in time units (distance / robot k's speed),
    #            travelled row → column: the depot slot's column is robot k's end
    #            (sine_jax.problem.problem.slot_distances); 0 on padding. Or the same values
    #            computed from the slots' coordinates (sine_jax.metric.PointDistances, large
    #            sparse layouts: sine_jax.layout.use_points), read the same way
    log_eta: jax.Array  # (m, W, W) float32 log(1/d), duplicate points get a tiny d
    backbone: jax.Array  # (m, W, W) float32 1 on B_k = T* ∩ (V_k × V_k) (depot edges included);
    #                      log ψ = log(ω)·backbone, so ω stays a traced Param.
    #                      Sparse layout (ColonyConfig.sparse): both (m, W, n_cand), on the
    #                      entries cand[..., :n_cand]
    valid: jax.Array  # (m, W) bool real slot (target or depot)
    size: jax.Array  # (m,) int32 targets per robot
    cand: jax.Array  # (m, W, K2) int32 nearest slots, nearest first (self-index padding), K2 ≥
    #                  n_cand (sampling uses the first n_cand, the stuck fallback all K2); 1 if dense
    seed_tours: jax.Array  # (m, W) int32 local Christofides seed cycle per robot, -1 padding
    seed_lengths: jax.Array  # (m,) float32
    nn_lengths: jax.Array  # (m,) float32 nearest-neighbour cycle per block (τ0 scale, C^nn)
    lo: jax.Array  # (m,) int32 min targets per robot (joint allocation)
    hi: jax.Array  # (m,) int32 max targets per robot (joint allocation)
    limit: jax.Array | None  # (m,) float32 most time per robot (max_length / speed); None = no range
    # local_search= only (None otherwise; sine_jax.local_search.form.build_colony_ls):
    ls: Any = None  # LSArrays over N LS nodes
    ls_ids: Any = None  # (m, W) int32 LS node of each local slot, -1 on padding
    ls_slot: Any = None  # (N,) int32 local slot of each LS node


class State(NamedTuple):
    """Evolving arrays of one colony run."""

    tau: jax.Array  # (m, W, W) float32 pheromone; (m, W, n_cand) in the sparse layout
    best_tours: jax.Array  # (m, W) int32 local visiting order of the best-so-far solution
    best_lengths: jax.Array  # (m,) float32
    best_obj: jax.Array  # () float32 J(λ) of the best-so-far
    rule_state: tuple  # states of the pheromone rules
    iteration: jax.Array  # () int32
    key: jax.Array  # PRNG key of the run


def as_params(params):
    """Cast every field of a Params NamedTuple (any family's) to a float32 array (a host
    ``numpy`` one: a jitted call takes it as it takes a device array, and nothing compiles
    for the cast)."""
    return type(params)(*[np.asarray(v, np.float32) for v in params])
