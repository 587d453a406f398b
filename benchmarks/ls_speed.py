"""Speed of the device local search: one best_move evaluation and a capped search.

    python benchmarks/ls_speed.py INSTANCE M     # e.g. rat783 8, lin318 3

The problem: TSPLIB INSTANCE, M robots at depot node 1, 1 … ⌈(n−1)/M⌉ targets each; the start is
a random split of the targets (seed 0), λ = 0, moves between robots on. Prints the mean of 20
best_move calls (ms) and the wall time of one 200-move search after its compilation.
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import sine_jax as sj
from sine_jax.local_search.core import best_move, local_search
from sine_jax.local_search.form import build_ls_arrays, to_ls


def main() -> None:
    sj.configure()  # XLA's CPU kernels, as the command line runs (before JAX starts)
    name, m = sys.argv[1], int(sys.argv[2])
    inst = sj.load_tsplib(name)
    p = sj.Problem(inst, m, depots=0, max_targets=-(-(inst.n - 1) // m))
    ls = build_ls_arrays(p)
    t = np.random.default_rng(0).permutation(p.targets)
    r, c = to_ls(p, np.array_split(t, m))
    r, c = jnp.asarray(r), jnp.asarray(c)
    f = jax.jit(lambda r, c: best_move(r, c, ls, 0.0, True, True)[0])
    f(r, c).block_until_ready()
    t0 = time.perf_counter()
    for _ in range(20):
        f(r, c).block_until_ready()
    print(name, m, "best_move ms", (time.perf_counter() - t0) / 20 * 1e3)
    g = jax.jit(lambda r, c: local_search(r, c, ls, 0.0, True, True, max_moves=200))
    g(r, c).moves.block_until_ready()
    t0 = time.perf_counter()
    s = g(r, c)
    s.moves.block_until_ready()
    print("LS 200 moves s", time.perf_counter() - t0, int(s.moves))


if __name__ == "__main__":
    main()
