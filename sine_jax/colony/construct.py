"""Tour construction on device: all ants × robots at once, ``lax.scan`` over steps.

Every (ant, robot) pair is one row of a flat batch ``B = n_ants · m`` (row ``b`` belongs to
robot ``b % m``). Rows are processed together rather than through ``vmap`` so that the
candidate-list fallback (an O(W) pass over a row's distances) runs, in a batch-level loop, only
for the rows that need it.

Sampling is Gumbel-max: ``argmax_j (logit_j + G_j)`` with ``G = −log(−log U)`` is an exact draw
from ``softmax(logit)`` restricted to the unmasked entries, i.e. the paper's roulette wheel
``p_ij ∝ τ^α η^β ψ^γ``. On candidate lists it is computed in its exponentiated (race) form,
``argmax_j w_j / E_j`` with ``w = exp(logit − max)`` tabled once per construction and
``E = −log U``: the same argmax of the same ``U`` (up to float rounding on near-ties) at one
logarithm per entry instead of two.

The candidate step has two forms with the same tours. The vector form batches the stuck rows'
fallback and marks the visited slots with a scatter: it suits runtimes that dispatch operation
by operation (a GPU; XLA's CPU thunks). The kernel form has no scatter and settles the rows one
at a time in a loop (the fallback where a row is stuck, then its visited mark): XLA's CPU
compiler then emits the whole step loop as one kernel, where those per-row operations cost a few
nanoseconds (:mod:`sine_jax._xla_flags`). ``ColonyConfig.kernel`` picks the form (``prepare``
sets it from :func:`small_loops`), so the choice is part of the compiled configuration.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from .. import _xla_flags, metric, reduce
from . import sampling as rng
from .construct_joint import construct_joint
from .sampling import NEG, argmax_last
from .types import ColonyConfig, Params, ProblemArrays

#: Stuck rows (every candidate visited) looked up per step in the longer sorted list: at least
#: ``FALLBACK_ROWS``, and one in ``FALLBACK_PER`` of the construction's rows (a batch folds many
#: colonies into its rows). On pr1002 with 20 candidates 3.7 % of the ant-steps are stuck, 1.1 %
#: even in the 64-long sorted list (one seed, 50 ants, τ = 1: measured 2026-12-17).
FALLBACK_ROWS = 8
FALLBACK_PER = 8
#: Rows per trip of the loop that serves the rest (rows beyond those looked up, and rows whose
#: whole sorted list is visited) with a dense pass over their own block row: O(rows · W), never a
#: pass over every row. With 50 rows a quarter of the steps need it, mostly for one row, so
#: trips of one row; a batch's trips take one in ``DENSE_PER`` of its rows.
DENSE_ROWS = 1
DENSE_PER = 64
#: Widest block (slots) that takes the kernel form where loops compile to one kernel. Its
#: rows settle one at a time on one core, and a row whose whole sorted list is visited makes a
#: dense pass over its block row there, O(W) each, so wide blocks lose: one construction of 50
#: ants (probe, interleaved, 2026-12-18), kernel against vector form: pr1002 7.1 against 10.4 ms,
#: fl1577 19.7 / 27.1, uniform-2392 21.2 / 40.1, uniform-3795 36.7 / 69.1, but rl5915 220 / 119,
#: uniform-6000 218 / 124 and rl11849 893 / 416 ms.
KERNEL_MAX_WIDTH = 4096
#: Construction steps per loop trip in the vector form (fewer loop overheads on a CPU; the kernel
#: form makes one step per trip).
SCAN_UNROLL = 4
#: Largest noise buffer (steps × rows × width entries, float32: 64 MB) drawn in bulk per
#: iteration; larger constructions draw each step's noise inside the step (slower: rl11849 with
#: one robot and 50 ants, 12.3 M entries, 0.62 s per construction in-step against 0.56 s in
#: bulk, measured 2026-12-17).
BULK_NOISE_MAX = 1 << 24


def small_loops() -> bool:
    """Whether this process's programs should take the kernel form of the candidate step (the
    host's answer, which ``prepare`` puts in :attr:`ColonyConfig.kernel`): on a CPU backend where
    loops compile to one kernel (:mod:`sine_jax._xla_flags`). Elsewhere (a GPU, or the option not
    in effect) the vector form, whose scatters and batched fallback suit per-operation dispatch."""
    return _xla_flags.in_effect() and jax.default_backend() == "cpu"


def _kernel_form(cfg: ColonyConfig) -> bool:
    """Whether this construction takes the kernel form: candidate lists, blocks of up to
    ``KERNEL_MAX_WIDTH`` slots, and ``cfg.kernel`` (loops that compile to one kernel)."""
    return cfg.n_cand > 0 and cfg.width <= KERNEL_MAX_WIDTH and cfg.kernel


def logits(tau: jax.Array, arrays: ProblemArrays, params: Params) -> jax.Array:
    """``α·log τ + β·log η + γ·log ψ`` for every block: ``(m, W, W)`` float32, or
    ``(m, W, n_cand)`` on the candidate entries in the sparse layout.

    ``log ψ = log(ω)·1[(i, j) ∈ T*]`` (the paper's structural bias, eq. ψ).
    """
    log_psi = jnp.log(params.omega) * arrays.backbone
    return params.alpha * jnp.log(tau) + params.beta * arrays.log_eta + params.gamma * log_psi


def _start(key, cfg: ColonyConfig, arrays: ProblemArrays) -> jax.Array:
    """``(B,)`` start slot of every row: the depot slot, or a uniform random target of the subset."""
    B = cfg.n_ants * cfg.n_robots
    if cfg.has_depot:
        return jnp.full((B,), cfg.width - 1, jnp.int32)
    size = arrays.size[jnp.arange(B) % cfg.n_robots]
    u = jax.random.uniform(key, (B,))
    return jnp.minimum((u * size).astype(jnp.int32), size - 1)


def construct(
    key: jax.Array, logit: jax.Array, cfg: ColonyConfig, arrays: ProblemArrays, greedy_q0=0.0, lam=1.0
):
    """Build ``n_ants`` solutions of ``m`` tours each.

    Under ``vmap`` (``solve_batch``'s seeds × λ × Params grid) the colonies of the batch are
    folded into the rows of one construction (a ``custom_vmap`` rule), so the candidate
    fallback's batch-level loop stays one loop over the stuck rows instead of becoming a
    ``vmap``-ed loop that would run its pass for every colony on every trip. Each row's
    choices depend only on its own colony's key, so a batched run gives exactly the tours of
    separate runs. (The kernel form then builds the folded colonies one after another.)

    Args:
      key: PRNG key for this iteration's construction.
      logit: ``(m, W, W)`` log-desirabilities (see :func:`logits`); ``(m, W, n_cand)`` in the
        sparse layout (``cfg.sparse``).
      cfg: static config.
      arrays: prepared problem arrays.
      greedy_q0: probability of the pseudo-random-proportional greedy choice (ACS); 0 = pure
        roulette wheel (the paper).
      lam: λ, read only by joint allocation (``cfg.joint``: :mod:`.construct_joint`).

    Returns:
      ``(n_ants, m, W)`` int32 local visiting orders: slot 0 is the start (the depot slot with
      depots), then the visited slots; ``-1`` after a robot's subset is exhausted.
    """
    if cfg.joint:
        return construct_joint(key, logit, cfg, arrays, greedy_q0, lam)
    A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
    k_start, k_steps = jax.random.split(key)
    start = _start(k_start, cfg, arrays)
    seed = rng.seed_words(k_steps)
    q0 = jnp.asarray(greedy_q0, jnp.float32)
    tours = _folded(cfg)(seed[None], start[None], logit[None], q0[None], arrays)
    return tours[0].reshape(A, m, W)


@functools.cache
def _folded(cfg: ColonyConfig):
    """``f(seed (C, 2), start (C, B), logit (C, m, W, W or K), q0 (C,), arrays) -> (C, B, W)`` whose
    ``vmap`` folds the mapped axis into ``C`` (recursively, so nested ``vmap``s fold too)."""

    @jax.custom_batching.custom_vmap
    def f(seed, start, logit, q0, arrays):
        return _rows(seed, start, logit, q0, arrays, cfg)

    @f.def_vmap
    def rule(axis_size, in_batched, seed, start, logit, q0, arrays):
        *flags, a_flags = in_batched
        if any(jax.tree.leaves(a_flags)):  # per-colony problem arrays: plain vmap (correct, slower)
            axes = [0 if b else None for b in flags] + [jax.tree.map(lambda b: 0 if b else None, a_flags)]
            out = jax.vmap(lambda *xs: _rows(*xs, cfg), in_axes=tuple(axes))(seed, start, logit, q0, arrays)
            return out, True
        xs = [
            x if b else jnp.broadcast_to(x, (axis_size, *x.shape))
            for x, b in zip((seed, start, logit, q0), flags)
        ]
        C = xs[0].shape[1]
        out = f(*[x.reshape((axis_size * C, *x.shape[2:])) for x in xs], arrays)
        return out.reshape((axis_size, C, *out.shape[1:])), True

    return f


def _first_rows(mask: jax.Array, size: int) -> jax.Array:
    """The indices of the first ``size`` rows where ``mask`` holds, in order, padded with
    ``len(mask)``: ``jnp.nonzero(mask, size=size, fill_value=len(mask))`` as a running count
    and one scatter (nonzero takes five operations)."""
    n = mask.shape[0]
    slot = jnp.where(mask, jnp.cumsum(mask.astype(jnp.int32)) - 1, size)  # k-th such row → k
    return jnp.full((size,), n, jnp.int32).at[slot].set(jnp.arange(n, dtype=jnp.int32), mode="drop")


def _pack_bits(v: jax.Array) -> jax.Array:
    """``(R, W)`` bool → ``(R, ⌈W/32⌉)`` uint32 words, bit ``c % 32`` of word ``c // 32`` for
    column ``c`` (the columns past ``W`` set: padding counts as visited)."""
    R, W = v.shape
    nw = -(-W // 32)
    v = jnp.pad(v, ((0, 0), (0, nw * 32 - W)), constant_values=True)
    shift = jnp.arange(32, dtype=jnp.uint32)
    return jnp.sum(v.reshape(R, nw, 32).astype(jnp.uint32) << shift, axis=-1, dtype=jnp.uint32)


def _bits_at(words: jax.Array, c: jax.Array) -> jax.Array:
    """The bits of columns ``c`` (``(..., k)``) in rows of words (``(..., ⌈W/32⌉)``), as bool."""
    w = jnp.take_along_axis(words, c >> 5, axis=-1)
    return ((w >> (c & 31).astype(jnp.uint32)) & 1).astype(bool)


def _unpack_row(words: jax.Array, W: int) -> jax.Array:
    """One row of words → its ``W`` bits as bool."""
    return ((words[:, None] >> jnp.arange(32, dtype=jnp.uint32)) & 1).astype(bool).reshape(-1)[:W]


def _first_unvisited(e: jax.Array, seen: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Along the last axis of the sorted lists ``e``: the index of the first entry whose flag in
    ``seen`` is false (the list's length where none is), and that entry (the last one where none)."""
    j = reduce.first_true(~seen)
    return j, jnp.take_along_axis(e, jnp.minimum(j, e.shape[-1] - 1)[..., None], -1)[..., 0]


@dataclasses.dataclass(frozen=True)
class _Cand:
    """A candidate construction's tables, flattened for plain row gathers.

    Attributes:
      cand_f: ``(m·W, K)`` candidate slots (row ``robot·W + slot``).
      wt_f: ``(C·m·W, K)`` their race weights (row ``block·W + slot``; Gumbel-max in race form,
        the module docstring).
      ext_f: ``(m·W, K2)`` the longer distance-sorted lists (``K2 ≥ K``).
      eta_f: ``(m·W, W)`` log η rows for the nearest slot (dense layout); ``None`` in the
        sparse layout, which reads the distances.
      F, G: stuck rows looked up in the sorted lists per step, and rows per dense trip.
    """

    cand_f: jax.Array
    wt_f: jax.Array
    ext_f: jax.Array
    eta_f: jax.Array | None
    F: int
    G: int


@dataclasses.dataclass(frozen=True)
class _Build:
    """One construction's trace-time values, shared by its steps: ``R = C·n_ants·m`` flat rows,
    row ``r`` being robot ``r % m`` of colony ``r // (n_ants·m)``.

    Attributes:
      cfg, arrays: the construction's config and problem arrays.
      seed: ``(C, 2)`` the colonies' noise streams; greedy_seed: their greedy-rule streams.
      q0: ``(R,)`` each row's greedy probability.
      rows, robot, block: ``(R,)`` row ids, their robots, and their index into the per-colony
        ``(C·m)`` blocks.
      n_todo: ``(R,)`` the steps that move.
      width: entries per row drawn each step (``K`` candidates, or ``W`` slots dense).
      bulk: noise drawn for every step at once (else inside each step).
      kernel: the kernel form (:func:`_kernel_form`).
      tables: the candidate tables (:class:`_Cand`), or dense the ``(C·m·W, W)`` logit rows.
    """

    cfg: ColonyConfig
    arrays: ProblemArrays
    seed: jax.Array
    greedy_seed: jax.Array
    q0: jax.Array
    rows: jax.Array
    robot: jax.Array
    block: jax.Array
    n_todo: jax.Array
    width: int
    bulk: bool
    kernel: bool
    tables: _Cand | jax.Array

    @property
    def R(self) -> int:
        """Rows of the construction."""
        return self.rows.shape[0]

    @property
    def B(self) -> int:
        """Rows per colony (``n_ants·m``)."""
        return self.cfg.n_ants * self.cfg.n_robots


def _tables(logit, arrays: ProblemArrays, cfg: ColonyConfig, C: int, R: int) -> _Cand | jax.Array:
    """:class:`_Build`'s per-construction tables: with candidates :class:`_Cand`; dense, the
    flattened logits."""
    m, W = cfg.n_robots, cfg.width
    if cfg.n_cand == 0:
        return logit.reshape(C * m * W, W)
    K = cfg.n_cand
    cand = arrays.cand[..., :K]
    cand_f = cand.reshape(m * W, K)
    eta_f = None
    if cfg.sparse:  # the logits are already the candidate entries'
        cl_f = logit.reshape(C * m * W, K)
    else:
        cl_f = jnp.take_along_axis(logit, cand[None], axis=3).reshape(C * m * W, K)
        eta_f = arrays.log_eta.reshape(m * W, W)
    return _Cand(
        cand_f=cand_f,
        eta_f=eta_f,
        wt_f=rng.race_weights(cl_f),
        ext_f=arrays.cand.reshape(m * W, -1),
        F=min(R, max(FALLBACK_ROWS, R // FALLBACK_PER)),
        G=min(R, max(DENSE_ROWS, R // DENSE_PER)),
    )


def _noise(b: _Build, t) -> jax.Array:
    """Gumbel noise of step(s) ``t``: the colony's stream at step ``t``, positions (row in
    colony, entry), as ``(*t.shape, R, width)``; exponential noise ``E`` with candidates."""
    draw = rng.exponential if b.cfg.n_cand > 0 else rng.gumbel
    g = jax.vmap(lambda s: draw(s, t, (b.B, b.width)))(b.seed)  # (C, [S,] B, width)
    return jnp.moveaxis(g, 0, -3).reshape((*jnp.shape(t), b.R, b.width))


def _nearness(b: _Build, tabs: _Cand, r, c) -> jax.Array:
    """Rows ``r`` at slots ``c``: larger is nearer (log η, or −d from the distance rows or the
    coordinates in the sparse layout)."""
    if tabs.eta_f is None:
        return -metric.rows(b.arrays.dist, b.robot[r], c)
    return tabs.eta_f[b.robot[r] * b.cfg.width + c]


def _nearest_dense(b: _Build, tabs: _Cand, r, c, seen) -> jax.Array:
    """Rows ``r`` at slots ``c``, their visited flags ``seen``: the nearest unvisited slot (log η
    is monotone in d; duplicates at d = 0 first)."""
    return argmax_last(jnp.where(seen, NEG, _nearness(b, tabs, r, c)))


def _choose(b: _Build, tabs: _Cand, cur, visited, t, g, ug):
    """Each row's draw among its unvisited candidates: ``(sid, pick, stuck)``, ``sid`` the rows'
    candidate-table rows and ``stuck`` the rows with none left."""
    W = b.cfg.width
    sid = b.robot * W + cur
    c = tabs.cand_f[sid]  # (R, K)
    vc = _bits_at(visited, c) if b.kernel else jnp.take_along_axis(visited, c, axis=1)
    wc = jnp.where(vc, -1.0, tabs.wt_f[b.block * W + cur])  # g: exponential noise E
    j = argmax_last(wc / g)
    if b.cfg.greedy:
        j = jnp.where(ug < b.q0, argmax_last(wc), j)
    pick = jnp.take_along_axis(c, j[:, None], 1)[:, 0]
    return sid, pick, jnp.all(vc, axis=-1) & (t < b.n_todo)


def _kernel_step(b: _Build, tabs: _Cand, cur, visited, t, g, ug, moves):
    """The kernel form's step (one kernel per loop, ``sine_jax._xla_flags``): no scatter, rows
    settled one by one. A stuck row (every candidate visited) takes the nearest unvisited slot:
    the first unvisited entry of its distance-sorted list ``arrays.cand`` (K2 ≥ K), else a dense
    pass over its block row; then the row's pick is marked visited (a bit of a word)."""
    W = b.cfg.width
    sid, pick, stuck = _choose(b, tabs, cur, visited, t, g, ug)

    def settle(r, c):
        nxt, visited = c
        s_r, c_r, n_r = sid[r], cur[r], nxt[r]  # scalars: the branches take no row arrays

        def nearest(vis):
            e = tabs.ext_f[s_r]  # (K2,)
            j, first = _first_unvisited(e, _bits_at(vis[r], e))
            return jax.lax.cond(
                j < e.shape[0],
                lambda _: first,
                lambda _: _nearest_dense(b, tabs, r, c_r, _unpack_row(vis[r], W)),
                None,
            )

        v = jax.lax.cond(stuck[r], nearest, lambda vis: n_r, visited)
        nxt = jax.lax.dynamic_update_slice(nxt, v[None], (r,))
        word = visited[r, v >> 5] | (jnp.uint32(1) << (v & 31).astype(jnp.uint32))
        return nxt, jax.lax.dynamic_update_slice(visited, word.reshape(1, 1), (r, v >> 5))

    nxt, visited = jax.lax.fori_loop(0, b.R, settle, (jnp.where(moves, pick, cur), visited))
    return (nxt, visited), jnp.where(moves, nxt, -1)


def _vector_candidate_next(b: _Build, tabs: _Cand, cur, visited, t, g, ug) -> jax.Array:
    """The vector form's candidate step: each row's next slot.

    Every candidate visited: take the nearest unvisited slot (the issue's rule; ACOTSP also
    leaves its candidate list only when it is exhausted). Only steps with such a row enter the
    fallback (a ``cond``: two steps in three on pr1002 with 50 ants). There up to F stuck rows
    look it up in the longer distance-sorted list ``arrays.cand`` (K2 ≥ K entries: F × K2
    gathers). The rows that leaves unresolved (stuck beyond the first F, or all K2 nearest
    visited) get a dense O(W) pass over their own block row, G rows per trip of a while loop
    that makes no trip on most steps. Every row gets the same slot whichever path serves it (the
    sorted list is the dense pass's order).
    """
    R, F, G = b.R, tabs.F, tabs.G
    sid, pick, stuck = _choose(b, tabs, cur, visited, t, g, ug)

    def dense_some(c):  # the dense pass for up to G of the rows still without a slot
        nxt, rem = c
        idx = _first_rows(rem, G)
        ii = jnp.minimum(idx, R - 1)
        nxt = nxt.at[idx].set(_nearest_dense(b, tabs, ii, cur[ii], visited[ii]), mode="drop")
        return nxt, rem.at[idx].set(False, mode="drop")

    def fallback(pick):
        idx = _first_rows(stuck, F)
        ii = jnp.minimum(idx, R - 1)
        e = tabs.ext_f[sid[ii]]  # (F, K2)
        j, first = _first_unvisited(e, visited[ii[:, None], e])  # j = K2: all K2 nearest visited
        # -1: all K2 visited; rows stuck beyond the first F keep their (visited) pick
        nxt = pick.at[idx].set(jnp.where(j < e.shape[1], first, -1), mode="drop")
        todo = (nxt < 0) | (stuck & (jnp.cumsum(stuck.astype(jnp.int32)) > F))
        return jax.lax.cond(
            jnp.any(todo),
            lambda a: jax.lax.while_loop(lambda c: jnp.any(c[1]), dense_some, a)[0],
            lambda a: a[0],
            (nxt, todo),
        )

    return jax.lax.cond(jnp.any(stuck), fallback, lambda p: p, pick)


def _dense_next(b: _Build, logit_f: jax.Array, cur, visited, g, ug) -> jax.Array:
    """Dense construction's step: each row's Gumbel-max draw over its unvisited slots
    (``logit_f``: the ``(C·m·W, W)`` logit rows)."""
    row = jnp.where(visited, NEG, logit_f[b.block * b.cfg.width + cur])  # (R, W)
    nxt = argmax_last(row + g)
    if b.cfg.greedy:
        nxt = jnp.where(ug < b.q0, argmax_last(row), nxt)
    return nxt


def _step(b: _Build, carry, x):
    """One construction step for every row: ``((cur, visited), x = (t, noise)) → ((next,
    visited), next or -1 where the row no longer moves)``."""
    cur, visited = carry
    t, g = x
    if not b.bulk:
        g = _noise(b, t)
    ug = None
    if b.cfg.greedy:
        ug = jax.vmap(lambda s: rng.uniform(s, t, (b.B,)))(b.greedy_seed).reshape(b.R)
    moves = t < b.n_todo
    tabs = b.tables
    if isinstance(tabs, _Cand) and b.kernel:
        return _kernel_step(b, tabs, cur, visited, t, g, ug, moves)
    if isinstance(tabs, _Cand):
        nxt = _vector_candidate_next(b, tabs, cur, visited, t, g, ug)
    else:
        nxt = _dense_next(b, tabs, cur, visited, g, ug)
    nxt = jnp.where(moves, nxt, cur)
    visited = visited.at[b.rows, nxt].set(True)
    return (nxt, visited), jnp.where(moves, nxt, -1)


def _rows(seed, start, logit, q0, arrays: ProblemArrays, cfg: ColonyConfig) -> jax.Array:
    """The construction proper for ``C`` colonies at once: ``R = C·n_ants·m`` flat rows; row
    ``r`` is robot ``r % m`` of colony ``r // (n_ants·m)``."""
    A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
    C = seed.shape[0]
    if C > 1 and _kernel_form(cfg):
        # One colony after another: each colony's tables (its weights: W × K floats) stay in
        # cache through its construction, where a step over every colony's rows would touch
        # them all (32 pr1002 colonies: 2.6 MB per step). Rows are independent: the same tours.
        def one(a):
            s, st, lg, q = a
            return _rows(s[None], st[None], lg[None], q[None], arrays, cfg)[0]

        return jax.lax.map(one, (seed, start, logit, q0))
    B = A * m
    R = C * B
    rows = jnp.arange(R)
    robot = rows % m
    block = rows // B * m + robot  # index into the per-colony (C·m) blocks
    cur0 = start.reshape(R)
    visited = ~arrays.valid[robot]  # padding counts as visited
    visited = visited.at[rows, cur0].set(True)
    n_todo = arrays.size[robot] - (0 if cfg.has_depot else 1)  # steps that move
    q0 = jnp.repeat(q0, B)
    tables = _tables(logit, arrays, cfg, C, R)
    width = cfg.n_cand if cfg.n_cand > 0 else W  # entries drawn per row and step
    # Noise drawn for all steps in one fused kernel (cheaper on the CPU) unless the buffer
    # would be large (dense construction on big blocks); the numbers are the same either way.
    b = _Build(
        cfg=cfg,
        arrays=arrays,
        seed=seed,
        greedy_seed=seed,  # replaced below, after the bulk noise (the trace's order)
        q0=q0,
        rows=rows,
        robot=robot,
        block=block,
        n_todo=n_todo,
        width=width,
        bulk=cfg.n_steps * R * width <= BULK_NOISE_MAX,
        kernel=_kernel_form(cfg),
        tables=tables,
    )
    steps = jnp.arange(cfg.n_steps)
    xs = (steps, _noise(b, steps) if b.bulk else jnp.zeros((cfg.n_steps, 0)))
    b = dataclasses.replace(b, greedy_seed=rng.substream(seed, 0))
    if b.kernel:  # visited flags as bits: 1/8 of the memory (a 32-seed batch's fit in cache)
        visited = _pack_bits(visited)
    step = functools.partial(_step, b)
    (_, _), seq = jax.lax.scan(step, (cur0, visited), xs, unroll=1 if b.kernel else SCAN_UNROLL)
    tours = jnp.concatenate([cur0[None], seq], axis=0).T  # (R, W)
    return tours.reshape(C, B, W)
