"""sine+ under a time limit, as a new user calls it: wall time and answer for several budgets,
with JAX's persistent compilation cache empty (cold: tracing + compilation count against T) and
filled (warm: a second process, tracing only).

    python benchmarks/anytime.py [--instance eil51] [--robots 3] [--lam 0] [--times 5,10,20]

Each (cache, T) cell runs in a fresh process: ``sj.solve(prob, "sine+", lam=λ, time_limit=T)``
with a shared depot (TSPLIB node 1), nothing else set.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

CELL = """
import json, sys, time
t0 = time.perf_counter()
import sine_jax as sj
sj.configure()
inst = sj.load_tsplib({instance!r})
prob = sj.Problem(inst, {robots}, depots=0)
t = time.perf_counter()
r = sj.solve(prob, "sine+", lam={lam}, time_limit={T})
print(json.dumps({{"wall": time.perf_counter() - t, "import": t - t0, "max": r.max, "total": r.total,
                  "colony_iters": r.n_iters, "ils_rounds": len(r.history.get("ils_best", [])),
                  "stop": r.stop_reason}}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instance", default="eil51")
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--lam", type=float, default=0.0)
    ap.add_argument("--times", default="5,10,20")
    args = ap.parse_args(argv)
    times = [float(x) for x in args.times.split(",")]
    print(f"# sine+ anytime: {args.instance}, {args.robots} robots, shared depot, λ = {args.lam}")
    print()
    print("| cache | T s | wall s | max | total | colony it | ILS rounds | stop |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for cache in ("cold", "warm"):
            for T in times:
                env = dict(os.environ)
                env.pop("JAX_COMPILATION_CACHE_DIR", None)
                env["SINE_JAX_CACHE"] = str(Path(d) / (f"c{T}" if cache == "cold" else "shared"))
                if cache == "warm":  # fill it once with the same shapes
                    code = CELL.format(instance=args.instance, robots=args.robots, lam=args.lam, T=T)
                    subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, check=True)
                code = CELL.format(instance=args.instance, robots=args.robots, lam=args.lam, T=T)
                p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
                if p.returncode:
                    print(p.stderr, file=sys.stderr)
                    return 1
                r = json.loads(p.stdout.strip().splitlines()[-1])
                print(
                    f"| {cache} | {T:g} | {r['wall']:.2f} | {r['max']:.2f} | {r['total']:.2f} | "
                    f"{r['colony_iters']} | {r['ils_rounds']} | {r['stop']} |",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
