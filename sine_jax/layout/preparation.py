"""HOST → DEVICE bridge: :func:`prepare` turns a Problem, a partition and the structural
priors into the colony's block layout, device arrays and static config (:class:`Prepared`);
:func:`with_local_search` adds the local search's arrays."""

from __future__ import annotations

from dataclasses import dataclass, replace

import chex
import jax.numpy as jnp
import numpy as np

from .. import _device, priors
from ..colony.construct import small_loops
from ..colony.types import ColonyConfig, ProblemArrays
from ..local_search.form import build_colony_ls
from ..metric import PointDistances
from ..problem.constraints import RTOL, general_payload
from ..problem.problem import Problem
from .arrays import build_arrays
from .distances import use_points
from .memory import check_memory
from .options import check_int
from .slots import (
    AUTO_CAND_WIDTH,
    DEFAULT_CAND,
    Layout,
    block_order,
    block_width,
    build_joint_layout,
    build_layout,
)


# ------------------------------------------------------------------------------ preparation
@dataclass(frozen=True)
class Prepared:
    """A problem made ready for the device: layout, arrays, static config."""

    problem: Problem
    layout: Layout
    arrays: ProblemArrays
    cfg: ColonyConfig
    priors: dict


#: The seed-tour orders :func:`prepare` offers (``seed_tours``).
SEED_TOURS = ("restricted", "blocks", "auto")


def prepare(
    problem: Problem,
    n_ants: int = 50,
    partition: str | np.ndarray = "angle",
    candidates: int | str = "auto",
    seed: int = 0,
    chunk: int = 50,
    greedy: bool = False,
    bucketed: bool = True,
    sparse: bool | str = "auto",
    points: bool | str = "auto",
    seed_tours: str = "restricted",
) -> Prepared:
    """Compute the host priors and build the device arrays.

    Args:
      problem: the problem.
      n_ants: ants per iteration.
      partition: ``"angle"``, ``"kmeans"``, ``"mst"`` (see :func:`sine_jax.priors.partition`),
        an explicit ``(n,)`` label array (``-1`` on depots), or ``"joint"``: no fixed split,
        the ants allocate targets while they build (:mod:`sine_jax.colony.construct_joint`).
      candidates: candidate-list length ``K`` (0 = dense), or ``"auto"``: ``K = 20`` when a
        robot block is wider than :data:`AUTO_CAND_WIDTH`.
      seed: partition seed (k-means initialisation).
      chunk: iterations per compiled scan chunk.
      greedy: compile in the greedy choice (``Params.q0``).
      bucketed: round the block width up by :func:`bucket` (padding slots), so that nearby
        problem sizes reuse the compiled programs; ``False``: the exact width.
      sparse: hold τ, log η and the backbone only on the candidate edges, ``(m, W, K)``
        instead of ``(m, W, W)`` (:class:`~sine_jax.colony.types.ColonyConfig`'s ``sparse``):
        ``"auto"`` (default) wherever candidate lists are on and the partition is fixed
        (joint allocation reads the dense arrays); ``True`` requires that; ``False``: dense.
        The solver passes ``False`` for the algorithms whose rules need the dense τ
        (:func:`sine_jax.search.colony.supports_sparse`).
      points: compute the distances on device from the coordinates instead of holding the
        ``m × W × W`` matrix (:func:`use_points`; sparse layout only): ``"auto"`` (default)
        above :data:`POINT_MIN_ENTRIES` entries where the metric allows it; ``True`` requires
        it; ``False``: the matrix.
      seed_tours: the order of each block's members, which is its seed tour:
        ``"restricted"`` (default, SINE's ``T*|V_k``): the Christofides tour of all nodes
        restricted to the block; ``"blocks"``: a Christofides tour of the block's own targets
        (and its depot), :func:`block_order` (fixed partitions only; on the paper's rl1304
        with 2 robots it starts the search 6 % shorter); ``"auto"``: ``"blocks"`` where some
        block holds more than :data:`AUTO_CAND_WIDTH` targets, else ``"restricted"`` (small
        blocks: the restricted tour has few jumps, and on mTSPLib's rat99 with 5 robots at
        40 s it measured better).
    """
    joint = isinstance(partition, str) and partition == "joint"
    n_ants, chunk = _check_options(problem, n_ants, chunk, partition, candidates, sparse, points, seed_tours)
    switches = _Switches(problem, candidates, sparse, points, joint)
    # Before any prior: the narrowest layout possible (joint: every block holds all targets).
    fewest = problem.n_targets if joint else -(-problem.n_targets // problem.n_robots)
    narrowest = block_width(fewest, problem.mode != "free", bucketed)
    k0, sparse0 = switches.cand(narrowest)
    check_memory(
        problem, narrowest, n_ants=n_ants, n_cand=k0 * sparse0, points=switches.on_points(narrowest, sparse0)
    )
    mst = priors.mst(problem)
    ch = priors.christofides(problem)
    labels, layout = _layout(problem, partition, ch.tour, seed, seed_tours, bucketed)
    n_cand, sparse, on_points = switches.resolve(layout.width)
    check_memory(problem, layout.width, n_ants=n_ants, n_cand=n_cand if sparse else 0, points=on_points)
    arrays = build_arrays(problem, layout, mst.edges, n_cand, sparse=sparse, points=on_points)
    cfg = ColonyConfig(
        n_ants=n_ants,
        n_robots=problem.n_robots,
        width=layout.width,
        has_depot=layout.has_depot,
        n_cand=min(n_cand, int(arrays.cand.shape[-1])) if n_cand > 0 else 0,
        chunk=chunk,
        greedy=greedy,
        joint=joint,
        sparse=sparse,
        kernel=small_loops(),
    )
    _check_arrays(arrays, problem.n_robots, layout.width, cfg.n_cand if sparse else layout.width)
    return Prepared(problem, layout, arrays, cfg, {"mst": mst, "christofides": ch, "labels": labels})


def _check_options(problem: Problem, n_ants, chunk, partition, candidates, sparse, points, seed_tours):
    """:func:`prepare`'s options checked before any prior (``ValueError`` naming the field);
    returns ``(n_ants, chunk)`` as ints."""
    if seed_tours not in SEED_TOURS:
        raise ValueError(f"seed_tours: must be one of {', '.join(SEED_TOURS)}, got {seed_tours!r}")
    n_ants = check_int("n_ants", n_ants)
    use_points(problem, 0, points)  # validates the option
    chunk = check_int("chunk", chunk)
    if sparse not in ("auto", True, False):
        raise ValueError(f"sparse: must be 'auto', True or False, got {sparse!r}")
    joint = isinstance(partition, str) and partition == "joint"
    if sparse is True and (joint or candidates == 0):
        raise ValueError(
            "sparse: the sparse layout needs candidate lists (candidates > 0) and a fixed "
            f"partition, got candidates={candidates!r}, partition={partition!r}"
        )
    return n_ants, chunk


@dataclass(frozen=True)
class _Switches:
    """:func:`prepare`'s ``candidates``, ``sparse`` and ``points`` options, resolved for a
    layout of a given width (before the priors: the narrowest possible; then the real one)."""

    problem: Problem
    candidates: int | str
    sparse: bool | str
    points: bool | str
    joint: bool

    def cand(self, width: int) -> tuple[int, bool]:
        """``(n_cand, sparse)`` of a layout ``width`` slots wide."""
        if self.candidates == "auto":
            k = DEFAULT_CAND if width > AUTO_CAND_WIDTH else 0
        else:
            k = check_int("candidates", self.candidates, lo=0)
        return k, (bool(k > 0 and not self.joint) if self.sparse == "auto" else bool(self.sparse))

    def on_points(self, width: int, sparse: bool) -> bool:
        """Whether a layout ``width`` slots wide computes its distances from coordinates."""
        return sparse and use_points(self.problem, self.problem.n_robots * width**2, self.points)

    def resolve(self, width: int) -> tuple[int, bool, bool]:
        """``(n_cand, sparse, points)`` of the layout built, ``width`` slots wide; a
        ``ValueError`` where the options asked for what it cannot have."""
        n_cand, sparse = self.cand(width)
        if sparse and n_cand == 0:  # sparse=True with automatic candidates on a narrow layout
            raise ValueError(
                f"sparse: the sparse layout needs candidate lists, and candidates='auto' turns them "
                f"on only for blocks wider than {AUTO_CAND_WIDTH} slots (this one: {width})"
            )
        on_points = self.on_points(width, sparse)
        if self.points is True and not on_points:
            raise ValueError("points: distances from coordinates need the sparse layout (sparse=True)")
        return n_cand, sparse, on_points


def _layout(problem: Problem, partition, tour: np.ndarray, seed: int, seed_tours: str, bucketed: bool):
    """``(labels, layout)`` of :func:`prepare`'s ``partition`` (``labels`` None when joint),
    the blocks' members in the order ``seed_tours`` asks for (``tour``: the Christofides tour
    of all nodes)."""
    if isinstance(partition, str) and partition == "joint":
        if problem.requires is not None:
            raise ValueError("partition: 'joint' does not keep the robots' skills (requires); use a method")
        if general_payload(problem):
            raise ValueError(
                "partition: 'joint' does not keep the robots' capacities (demands); use a method"
            )
        if problem.mode == "free" and problem.n_targets < problem.n_robots:
            raise ValueError(
                f"partition: 'joint' with free cycles needs at least one target per robot, "
                f"got {problem.n_targets} targets for {problem.n_robots} robots"
            )
        return None, build_joint_layout(problem, order=tour, bucketed=bucketed)
    if isinstance(partition, str):
        labels = priors.partition(problem, method=partition, seed=seed)
    else:
        labels = np.asarray(partition)
        if labels.shape != (problem.n,):
            raise ValueError(f"partition: expected {problem.n} labels, got shape {labels.shape}")
    _check_labels(problem, labels)
    big = np.bincount(labels[labels >= 0], minlength=problem.n_robots).max() > AUTO_CAND_WIDTH
    # one robot: its block is every target, whose tour is the global one already
    own = problem.n_robots > 1 and (seed_tours == "blocks" or (seed_tours == "auto" and big))
    order = block_order(problem, labels) if own else tour
    return labels, build_layout(problem, labels, order=order, bucketed=bucketed)


def with_local_search(prep: Prepared, opts: dict | None) -> Prepared:
    """``prep`` with the local-search switches in its config and, when on, the LS arrays
    (:func:`sine_jax.local_search.form.build_colony_ls`) in its device arrays."""
    if opts is None:
        if prep.cfg.ls_ants == 0:
            return prep
        return replace(prep, cfg=replace(prep.cfg, ls_ants=0))
    inter = opts.get("inter", prep.cfg.joint)
    if inter and not prep.cfg.joint:
        raise ValueError(
            "local_search.inter: moves between robots need partition='joint' (a fixed "
            "partition keeps each robot's targets)"
        )
    arrays = prep.arrays
    if arrays.ls is None:
        ls, ids, slot = build_colony_ls(prep.problem, prep.layout)
        arrays = arrays._replace(ls=ls, ls_ids=_device.put(ids), ls_slot=_device.put(slot))
    cfg = replace(prep.cfg, ls_ants=opts["ants"], ls_moves=opts["moves"], ls_inter=inter)
    return replace(prep, arrays=arrays, cfg=cfg)


def _check_labels(problem: Problem, labels: np.ndarray) -> None:
    m = problem.n_robots
    t = problem.targets
    lab = labels[t]
    if np.any((lab < 0) | (lab >= m)):
        bad = int(t[np.argmax((lab < 0) | (lab >= m))])
        raise ValueError(f"partition: target {bad} has label {labels[bad]}, expected 0..{m - 1}")
    if problem.requires is not None and not problem.allowed[lab, t].all():
        j = int(np.argmin(problem.allowed[lab, t]))
        raise ValueError(
            f"partition: target {int(t[j])} is given to robot {int(lab[j])}, which lacks its skills "
            f"{sorted(problem.requires[int(t[j])])}"
        )
    if general_payload(problem):  # the required targets within capacity (the search sheds optional ones)
        req = problem.required_mask[t]
        load = np.bincount(lab[req], weights=problem.demand[t][req], minlength=m)
        cap = problem.capacities * (1 + RTOL)
        if np.any(load > cap):
            k = int(np.argmax(load > cap))
            what = "required targets" if not req.all() else "targets"
            raise ValueError(
                f"partition: robot {k} is given {what} of demand {load[k]:.6g} in all, above its "
                f"capacity {problem.capacities[k]:.6g}"
            )
    counts = np.bincount(lab, minlength=m)
    lo, hi = problem.bounds
    for k in range(m):
        if not lo[k] <= counts[k] <= hi[k]:
            raise ValueError(
                f"partition: robot {k} gets {counts[k]} targets, outside the bounds [{lo[k]}, {hi[k]}]"
            )


def _check_arrays(arrays: ProblemArrays, m: int, W: int, K: int) -> None:
    """Shapes and dtypes the device code relies on (chex asserts; a mismatch is a bug here);
    ``K`` the entries per slot of log η and the backbone (``W`` dense)."""
    if isinstance(arrays.dist, PointDistances):
        chex.assert_shape(arrays.dist.xy, (m, W, 2))
    else:
        chex.assert_shape(arrays.dist, (m, W, W))
        chex.assert_type(arrays.dist, jnp.float32)
    chex.assert_shape([arrays.log_eta, arrays.backbone], (m, W, K))
    chex.assert_shape([arrays.valid, arrays.seed_tours], (m, W))
    chex.assert_shape([arrays.size, arrays.seed_lengths, arrays.nn_lengths, arrays.lo, arrays.hi], (m,))
    chex.assert_type([arrays.log_eta, arrays.seed_lengths], jnp.float32)
    chex.assert_type([arrays.seed_tours, arrays.size, arrays.cand], jnp.int32)
