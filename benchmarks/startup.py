"""Time to the first solution in a fresh process, with the disk caches empty (cold) and filled
by the cold run before it (warm): the library call, or the command line.

    python benchmarks/startup.py [--sizes 50,200,1000] [--repeats 1] [--robots 3]
    python benchmarks/startup.py --cli [--sizes 50] [--repeats 5] [--tree DIR]

Library (default): each cell runs ``python -c`` in a fresh process (import included in its
wall time) on ``sj.generators.uniform(n + 1)``: ``n`` targets and a shared depot (node 0),
``--robots`` robots, after ``sj.configure()`` (the caches on), with a tiny budget:
``sj.solve(prob, n_iters=25, ils_steps=10)``, i.e. one colony chunk and one ILS chunk (10
rounds). Those are the programs a default ``sj.solve(prob)`` (no time limit) compiles (the
iteration and round budgets are traced), so the search part is short and the compilation is the
one a user pays. Reported: the median over repeats of the process's wall time, its import of
sine_jax, the ``sj.solve`` call, and the result's ``runtime``, ``compile_time`` (tracing and
compiling, or loading from the cache) and ``prepare_time``.

``--cli``: ``python -m sine_jax.cli solve uniform-{n+1} --robots R --depot 0 --time-limit 1 -q``
(sine+, the default), once cold, then ``--repeats`` warm runs, each a fresh process; reported:
the process wall time of the cold run and min / median / max of the warm ones (target at 50
targets: ≤ 3 s warm).

Cold: ``SINE_JAX_CACHE`` is a new empty folder; warm: later processes with that folder. Every
size (and, for the library, every repeat) starts from a new empty folder. ``--tree DIR`` runs
the children on the ``sine_jax`` of another checkout (its folder first on the path), so that a
before / after pair is measured by one script on one machine in one sitting; a tree from before
``sj.configure`` existed had its caches on at import.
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
#: The environment the children start from: this process's, before _common's sj.configure().
ENV = dict(os.environ)
sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import commit  # noqa: E402

CELL = """
import json, time
t0 = time.perf_counter()
import sine_jax as sj
t1 = time.perf_counter()
getattr(sj, "configure", lambda: None)()  # the caches on (older trees: on at import)
prob = sj.Problem(sj.generators.uniform({n} + 1, seed=0), {robots}, depots=0)
r = sj.solve(prob, n_iters=25, ils_steps=10)
t2 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "solve": t2 - t1, "runtime": r.runtime, "compile": r.compile_time,
                  "prepare": r.prepare_time, "objective": r.objective, "algorithm": r.algorithm}}))
"""

#: The targets this benchmark is held to (50 targets).
TARGETS = {"warm": 3.0, "cold": 10.0}


def _env(cache: Path, tree: Path) -> dict:
    env = {k: v for k, v in ENV.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "SINE_JAX_NO_CACHE")}
    env.update(SINE_JAX_CACHE=str(cache), PYTHONPATH=str(tree))
    return env


def _jax_version() -> str:
    p = subprocess.run(
        [sys.executable, "-c", "import jax; print(jax.__version__, jax.devices()[0].platform)"],
        capture_output=True,
        text=True,
    )
    return p.stdout.strip() or "unknown"


def _cell(n: int, robots: int, cache: Path, tree: Path) -> dict:
    code = CELL.format(n=n, robots=robots)
    t = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=tree, env=_env(cache, tree), capture_output=True, text=True
    )
    wall = time.perf_counter() - t
    if p.returncode:
        raise RuntimeError(f"n={n}: the child failed:\n{p.stderr}")
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["wall"] = wall
    return out


def _cli(n: int, robots: int, cache: Path, tree: Path) -> float:
    """Wall seconds of one ``sine-jax solve`` process (1-s time limit)."""
    args = ["solve", f"uniform-{n + 1}", "--robots", str(robots), "--depot", "0", "--time-limit", "1", "-q"]
    t = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "sine_jax.cli", *args],
        cwd=tree,
        env=_env(cache, tree),
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t
    if p.returncode:
        raise RuntimeError(f"n={n}: the CLI failed:\n{p.stderr}")
    return wall


def _header(args, what: str) -> None:
    print(f"# Time to the first solution ({what}, fresh process, import included)")
    print()
    print(f"- machine: {platform.platform()}, {platform.machine()}, {os.cpu_count()} CPU cores")
    where = f"commit {commit()}" if args.tree == ROOT else f"the tree {args.tree}"
    print(f"- python {platform.python_version()}, jax {_jax_version()}, {where}")
    given = sys.argv[1:] if args.argv is None else args.argv
    print(f"- command: python benchmarks/{Path(__file__).name} {' '.join(given)}")


def _library(args, sizes: list[int]) -> None:
    _header(args, "sine+, sj.solve")
    print(
        f"- problem: uniform(n + 1), {args.robots} robots, shared depot; "
        "sj.solve(prob, n_iters=25, ils_steps=10); "
        f"median of {args.repeats} repeat(s); targets at 50: warm ≤ {TARGETS['warm']:g} s, "
        f"cold ≤ {TARGETS['cold']:g} s"
    )
    print()
    cols = ["targets", "cache", "process wall s", "import s", "solve s", "runtime s", "compile_time s"]
    print("| " + " | ".join([*cols, "prepare_time s", "J"]) + " |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        runs: dict[str, list[dict]] = {"cold": [], "warm": []}
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory(prefix="sine_jax_startup_") as d:
                for cache in ("cold", "warm"):  # warm reuses what cold wrote
                    runs[cache].append(_cell(n, args.robots, Path(d), args.tree))
        for cache, rs in runs.items():

            def med(key, rs=rs):
                return statistics.median(r[key] for r in rs)

            print(
                f"| {n} | {cache} | {med('wall'):.2f} | {med('import'):.2f} | {med('solve'):.2f} | "
                f"{med('runtime'):.2f} | {med('compile'):.2f} | {med('prepare'):.2f} | "
                f"{med('objective'):.1f} |",
                flush=True,
            )


def _command_line(args, sizes: list[int]) -> None:
    _header(args, "sine-jax solve --time-limit 1")
    print(
        f"- problem: uniform-(n + 1), {args.robots} robots, depot 0, sine+ with a 1-s time limit; "
        f"one cold run, then {args.repeats} warm runs; target at 50: warm ≤ {TARGETS['warm']:g} s"
    )
    print()
    print("| targets | cold wall s | warm wall s: min | median | max | runs |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        with tempfile.TemporaryDirectory(prefix="sine_jax_startup_") as d:
            cold = _cli(n, args.robots, Path(d), args.tree)
            warm = [_cli(n, args.robots, Path(d), args.tree) for _ in range(args.repeats)]
        print(
            f"| {n} | {cold:.2f} | {min(warm):.2f} | {statistics.median(warm):.2f} | {max(warm):.2f} | "
            f"{len(warm)} |",
            flush=True,
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--sizes", default=None, help="targets per instance, comma-separated (default 50,200,1000; --cli 50)"
    )
    ap.add_argument(
        "--repeats", type=int, default=None, help="repeats per size (default 1; --cli: 5 warm runs)"
    )
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--cli", action="store_true", help="time the command line instead of sj.solve")
    ap.add_argument(
        "--tree", type=Path, default=ROOT, help="the checkout whose sine_jax runs (default this one)"
    )
    args = ap.parse_args(argv)
    args.argv = argv
    args.tree = args.tree.resolve()
    sizes = [int(x) for x in (args.sizes or ("50" if args.cli else "50,200,1000")).split(",") if x.strip()]
    args.repeats = args.repeats if args.repeats is not None else (5 if args.cli else 1)
    if args.repeats < 1 or not sizes:
        ap.error("need at least one size and one repeat")
    if not (args.tree / "sine_jax" / "__init__.py").is_file():
        ap.error(f"tree: {args.tree} holds no sine_jax package")
    (_command_line if args.cli else _library)(args, sizes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
