"""Record (or check) the golden file: every registered algorithm on three small problems.

    python tests/golden/record.py            # write tests/golden/golden.json
    python tests/golden/record.py --check    # compare the current code with it

Free cycles, one shared depot and per-robot depots; seeds 0-2; short fixed budgets so
that the whole file is a few minutes to regenerate. The routes and objective of every run
are stored; tests/test_golden.py compares a subset in the default suite and all of it
behind ``-m slow``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import sine_jax as sj

HERE = Path(__file__).parent
GOLDEN = HERE / "golden.json"
SEEDS = (0, 1, 2)


def problems():
    """The three problems (name -> Problem)."""
    inst = sj.generators.uniform(24, seed=7)
    return {
        "free": sj.Problem(inst, n_robots=3),
        "shared": sj.Problem(inst, n_robots=3, depots=0),
        "per-robot": sj.Problem(inst, n_robots=3, depots=[0, 1, 2]),
    }


def run(alg: str, prob, seed: int) -> dict:
    """One short run of ``alg``; its routes (as lists) and objective."""
    res = sj.solve(prob, alg, seed=seed, n_ants=8, n_iters=12, chunk=6, lam=0.5)
    return {
        "routes": [[int(x) for x in r] for r in res.routes],
        "objective": round(float(res.objective), 6),
    }


def record(algs=None) -> dict:
    out = {}
    for pname, prob in problems().items():
        for alg in algs or sorted(sj.ALGORITHMS):
            for seed in SEEDS:
                out[f"{pname}/{alg}/{seed}"] = run(alg, prob, seed)
                print(pname, alg, seed, out[f"{pname}/{alg}/{seed}"]["objective"], flush=True)
    return out


def main(argv: list[str]) -> int:
    if "--check" in argv:
        want = json.loads(GOLDEN.read_text())
        got = record()
        bad = [k for k in want if want[k] != got.get(k)]
        for k in bad:
            print(f"DIFF {k}: {want[k]} != {got.get(k)}")
        print(f"{len(want) - len(bad)}/{len(want)} identical")
        return 1 if bad else 0
    GOLDEN.write_text(json.dumps(record(), indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
