"""Replanning after a robot fails halfway (issue #36's target): a valid plan within 2 s warm
(compile cache filled), within 1 % of a cold 60 s solve of the same state.

    python benchmarks/replan.py [--targets 500] [--robots 8] [--fail 0] [--base-time 60]
                                [--warm-time 1.8] [--cold-time 60] [--lam 0.5] [--json OUT]

The plan: ``sj.solve`` of ``uniform-(targets+1)`` (seed 0; node 0 the shared depot) for
``--robots`` robots, ``--base-time`` seconds. The state: every robot has flown the first half of
its route (those targets ``done``, each robot at its last one), and robot ``--fail`` drops out.
Then, in this one process:

1. ``sj.replan(..., time_limit=--warm-time)`` once to fill the compile caches (in memory and on
   disk): its wall time is the *first* replan's;
2. the same call again: the *warm* replan — its wall time, whether its plan is valid
   (``sj.validate`` on the problem left, the range included) and its ``J``;
3. ``sj.solve`` of the same problem left from scratch (colony and ILS, no warm start) for
   ``--cold-time`` seconds: the *cold* reference ``J``.

Printed: the three wall times, the ``J``, total and longest route of each (length units of the
instance), the warm plan's gap to the cold one in %, and whether the targets hold (warm ≤ 2 s,
gap ≤ 1 %). ``--json`` writes the same figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import commit, machine

import sine_jax as sj


def halfway(prob: sj.Problem, routes, fail: int) -> dict:
    """Every robot's first half flown (done, each at its last one), robot ``fail`` lost."""
    done = [int(t) for r in routes for t in r[: len(r) // 2]]
    pos = [int(r[len(r) // 2 - 1]) if len(r) >= 2 else None for r in routes]
    return {"done": done, "positions": pos, "failed": [fail]}


def _timed(f, *a, **kw):
    t = time.perf_counter()
    out = f(*a, **kw)
    return out, time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=500)
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--fail", type=int, default=0, help="the robot that drops out (default 0)")
    ap.add_argument("--base-time", type=float, default=60.0, help="seconds of the first plan")
    # 1.8 s of search leaves the host work (the new problem, the warm start, the check) room
    # inside the 2-s target: a limit of 2.0 itself ends at 2.02 s wall (bf3526c, 2-core CPU)
    ap.add_argument("--warm-time", type=float, default=1.8, help="time limit of the replan (s)")
    ap.add_argument("--cold-time", type=float, default=60.0, help="seconds of the cold solve")
    ap.add_argument("--lam", type=float, default=0.5, help="λ of every run (default 0.5)")
    ap.add_argument("--json", metavar="OUT")
    args = ap.parse_args(argv)

    prob = sj.Problem(sj.generators.uniform(args.targets + 1, seed=0), args.robots, depots=0)
    base, t_base = _timed(sj.solve, prob, lam=args.lam, time_limit=args.base_time)
    state = halfway(prob, base.routes, args.fail)
    _, t_first = _timed(sj.replan, prob, base, state, time_limit=args.warm_time, lam=args.lam)
    warm, t_warm = _timed(sj.replan, prob, base, state, time_limit=args.warm_time, lam=args.lam)
    left = warm.problem  # the problem the state leaves (the same for the cold solve)
    valid, why = True, ""
    try:
        sj.validate(left, warm.result.routes)
    except ValueError as e:
        valid, why = False, str(e)
    cold, t_cold = _timed(sj.solve, left, lam=args.lam, time_limit=args.cold_time)
    gap = 100.0 * (warm.result.objective - cold.objective) / cold.objective
    out = {
        "machine": machine(),
        "commit": commit(),
        "targets": args.targets,
        "robots": args.robots,
        "fail": args.fail,
        "lam": args.lam,
        "base": {"wall_s": t_base, "J": base.objective, "total": base.total, "max": base.max},
        "first_replan_s": t_first,
        "warm": {
            "wall_s": t_warm,
            "runtime_s": warm.result.runtime,
            "compile_s": warm.result.compile_time,
            "valid": valid,
            "J": warm.result.objective,
            "total": warm.result.total,
            "max": warm.result.max,
            "max_increase": warm.max_increase,
            "moved": len(warm.moved),
        },
        "cold": {"wall_s": t_cold, "J": cold.objective, "total": cold.total, "max": cold.max},
        "gap_pct": gap,
        "target_met": bool(valid and t_warm <= 2.0 and gap <= 1.0),
    }
    print(f"{prob!r}: robot {args.fail} of {args.robots} lost halfway; {out['machine']}, {out['commit']}")
    print(f"base plan   {t_base:7.2f} s  J={base.objective:.2f}  total={base.total:.2f}  max={base.max:.2f}")
    print(f"first replan {t_first:6.2f} s  (fills the compile caches)")
    w = out["warm"]
    print(
        f"warm replan {t_warm:7.2f} s  J={w['J']:.2f}  total={w['total']:.2f}  max={w['max']:.2f}  "
        f"valid={valid}  moved={w['moved']}  longest route +{w['max_increase']:.2f} (whole routes)"
    )
    print(f"cold solve  {t_cold:7.2f} s  J={cold.objective:.2f}  total={cold.total:.2f}  max={cold.max:.2f}")
    print(
        f"gap warm vs cold: {gap:+.2f} %   target (valid, ≤ 2 s, ≤ 1 %): "
        + ("met" if out["target_met"] else "NOT met")
    )
    if not valid:
        print(f"invalid: {why}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
