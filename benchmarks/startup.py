"""Time to the first solution: a fresh process that imports sine_jax and solves once with
the default algorithm (sine+), with JAX's persistent compilation cache empty (cold) and
filled by the cold run before it (warm).

    python benchmarks/startup.py [--sizes 50,200,1000] [--repeats 1] [--robots 3]

Each cell runs ``python -c`` in a fresh process (import included in its wall time) on
``sj.generators.uniform(n + 1)``: ``n`` targets and a shared depot (node 0), ``--robots``
robots, with a tiny budget: ``sj.solve(prob, n_iters=25, ils_steps=10)``, i.e. one colony
chunk (sine+'s 25 iterations) and one ILS chunk (10 rounds). Those are the programs a default
``sj.solve(prob)`` (no time limit) compiles (the iteration and round budgets are traced), so
the search part is short and the compilation is the one a user pays. (A ``time_limit`` run
compiles a one-round ILS chunk instead, of about the same cost.)

Cold: ``SINE_JAX_CACHE`` is a new empty folder (the priors' cache, under it too, is empty);
warm: a second fresh process with that folder. Every repeat starts from a new empty folder.
Reported: the median over repeats of the process's wall time, its import of sine_jax, the
``sj.solve`` call, and the result's ``runtime`` and ``compile_time`` (tracing and compiling,
or loading from the cache).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import commit  # noqa: E402

CELL = """
import json, time
t0 = time.perf_counter()
import sine_jax as sj
t1 = time.perf_counter()
prob = sj.Problem(sj.generators.uniform({n} + 1, seed=0), {robots}, depots=0)
r = sj.solve(prob, n_iters=25, ils_steps=10)
t2 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "solve": t2 - t1, "runtime": r.runtime,
                  "compile": r.compile_time, "objective": r.objective, "algorithm": r.algorithm}}))
"""

#: The targets this benchmark is held to (50 targets).
TARGETS = {"warm": 3.0, "cold": 10.0}


def _jax_version() -> str:
    p = subprocess.run(
        [sys.executable, "-c", "import jax; print(jax.__version__, jax.devices()[0].platform)"],
        capture_output=True,
        text=True,
    )
    return p.stdout.strip() or "unknown"


def _cell(n: int, robots: int, cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "SINE_JAX_NO_CACHE")}
    env["SINE_JAX_CACHE"] = str(cache)
    code = CELL.format(n=n, robots=robots)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode:
        raise RuntimeError(f"n={n}: the child failed:\n{p.stderr}")
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["wall"] = wall
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="50,200,1000", help="targets per instance, comma-separated")
    ap.add_argument("--repeats", type=int, default=1, help="cold + warm pairs per size (median)")
    ap.add_argument("--robots", type=int, default=3)
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.sizes.split(",") if x.strip()]
    if args.repeats < 1 or not sizes:
        ap.error("need at least one size and one repeat")

    print("# Time to the first solution (sine+, fresh process, import included)")
    print()
    print(f"- machine: {platform.platform()}, {platform.machine()}, {os.cpu_count()} CPU cores")
    print(f"- python {platform.python_version()}, jax {_jax_version()}, commit {commit()}")
    given = sys.argv[1:] if argv is None else argv
    print(f"- command: python benchmarks/{Path(__file__).name} {' '.join(given)}")
    print(
        f"- problem: uniform(n + 1), {args.robots} robots, shared depot; "
        "sj.solve(prob, n_iters=25, ils_steps=10); "
        f"median of {args.repeats} repeat(s); targets at 50: warm ≤ {TARGETS['warm']:g} s, "
        f"cold ≤ {TARGETS['cold']:g} s"
    )
    print()
    print("| targets | cache | process wall s | import s | solve s | runtime s | compile_time s | J |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        runs: dict[str, list[dict]] = {"cold": [], "warm": []}
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory(prefix="sine_jax_startup_") as d:
                for cache in ("cold", "warm"):  # warm reuses what cold wrote
                    runs[cache].append(_cell(n, args.robots, Path(d)))
        for cache, rs in runs.items():

            def med(key, rs=rs):
                return statistics.median(r[key] for r in rs)

            print(
                f"| {n} | {cache} | {med('wall'):.2f} | {med('import'):.2f} | {med('solve'):.2f} | "
                f"{med('runtime'):.2f} | {med('compile'):.2f} | {med('objective'):.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
