"""Time every host-side prior on TSPLIB instances of growing size; print a Markdown table.

    .venv/bin/python benchmarks/priors_bench.py                 # eil51 ... fl1577
    .venv/bin/python benchmarks/priors_bench.py --no-exact      # skip the slow blossom
    .venv/bin/python benchmarks/priors_bench.py eil51 d198 --robots 8

Caching is off (every number is a cold computation). Distances use TSPLIB rounding so tour
lengths compare with the published optima (``bestSolutions.txt``). ``dist`` is the one-off
dense matrix build, shared by the dense MST and everything after it.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

os.environ["SINE_JAX_NO_CACHE"] = "1"

import numpy as np

import sine_jax as sj
from sine_jax import priors
from sine_jax.problem.tsplib import find_file

DEFAULT = ["eil51", "eil101", "d198", "pcb442", "pr1002", "fl1577"]


def _timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _best() -> dict[str, float]:
    out = {}
    try:
        with open(find_file("bestSolutions.txt", ("",))) as f:
            for line in f:
                if ":" in line:
                    k, v = line.split(":", 1)
                    out[k.strip()] = float(v.split()[0])
    except (OSError, FileNotFoundError):
        pass
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("instances", nargs="*", default=DEFAULT)
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--no-exact", action="store_true", help="skip exact (blossom) matching")
    args = ap.parse_args(argv)
    best = _best()
    print(
        f"# priors benchmark — {datetime.date.today().isoformat()}, {_cpu()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}"
    )
    print(
        f"# partitions: {args.robots} robots, free cycles, balanced sizes; "
        "candidates k=20; times in seconds\n"
    )
    head = [
        "instance",
        "n",
        "odd",
        "dist",
        "mst",
        "mst sparse",
        "chr exact",
        "len/opt",
        "chr greedy",
        "len/opt",
        "angle",
        "kmeans",
        "mst-cut",
        "cand",
    ]
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for name in args.instances:
        inst = sj.load_tsplib(name, rounding="tsplib")
        prob = sj.Problem(inst, args.robots)
        _, t_dist = _timed(getattr, inst, "dist")
        tree, t_mst = _timed(priors.mst, inst, cache=False)
        sp, t_sp = _timed(priors.mst, inst, method="sparse", cache=False)
        assert abs(sp.weight - tree.weight) <= 1e-9 * tree.weight
        opt = best.get(name)
        row = [
            name,
            str(inst.n),
            str(tree.odd_vertices().size),
            f"{t_dist:.3f}",
            f"{t_mst:.3f}",
            f"{t_sp:.3f}",
        ]
        for matching in ("exact", "greedy"):
            if matching == "exact" and args.no_exact:
                row += ["–", "–"]
                continue
            c, t = _timed(priors.christofides, inst, matching=matching, tree=tree, cache=False)
            row += [f"{t:.2f}", f"{c.length / opt:.3f}" if opt else "–"]
        for method in ("angle", "kmeans", "mst"):
            _, t = _timed(priors.partition, prob, method, seed=0)
            row.append(f"{t:.3f}")
        _, t = _timed(priors.candidates, inst, k=20)
        row.append(f"{t:.3f}")
        print("| " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
