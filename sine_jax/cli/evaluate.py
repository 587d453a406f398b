"""``sine-jax evaluate``: re-score every route set of a saved file on its problem."""

from __future__ import annotations

from .._text import text_table
from ..objectives import check_lam_mu, evaluate
from ..problem.instance import length_unit
from ..solution_io import EVALUATION_FORMAT, _jsonable, problem_fields
from .outputs import fmt, route_text, write_json
from .problems import check_outputs
from .saved import load_saved, recorded, solutions


def _scores(args, problem, rec: dict) -> list[dict]:
    """Every route set's record: run, algorithm, seed, λ, μ, lengths, total, max, J, routes
    (λ and μ: the options', else the file's)."""
    out = []
    for i, sol in enumerate(solutions(rec)):
        lam = args.lam if args.lam is not None else recorded(sol, rec, "lam", 1.0)
        mu = args.mu if args.mu is not None else recorded(sol, rec, "mu", 0.0)
        check_lam_mu(lam, mu)
        ev = evaluate(problem, sol["routes"], lam=lam, mu=mu)
        out.append(
            {
                "run": i,
                "algorithm": recorded(sol, rec, "algorithm"),
                "seed": sol.get("seed"),
                "lam": ev.lam,
                "mu": ev.mu,
                "lengths": ev.lengths.tolist(),
                "total": ev.total,
                "max": ev.max,
                "objective": ev.objective,
                "routes": [r.tolist() for r in sol["routes"]],
            }
        )
    return out


def run(args) -> int:
    """``sine-jax evaluate``: re-score every route set of a saved file on its problem."""
    check_outputs(args.json)
    problem, rec = load_saved(args)
    unit, scale = length_unit(problem.instance)
    out = _scores(args, problem, rec)
    u = f" ({unit})" if unit else ""
    print(f"{problem!r}  {rec['format']}  {len(out)} route set(s)")
    if len(out) == 1:
        rows = [
            [str(k), str(len(r)), fmt(x / scale)]
            for k, (r, x) in enumerate(zip(out[0]["routes"], out[0]["lengths"]))
        ]
        print(text_table(rows, ["robot", "targets", f"length{u}"]))
    rows = [
        [
            str(o["run"]),
            str(o["algorithm"]),
            str(o["seed"]),
            fmt(o["lam"]),
            fmt(o["total"] / scale),
            fmt(o["max"] / scale),
            fmt(o["objective"] / scale),
        ]
        for o in out
    ]
    print(text_table(rows, ["run", "algorithm", "seed", "lam", f"total{u}", f"max{u}", f"J{u}"]))
    if args.routes:
        for o in out:
            for k, r in enumerate(o["routes"]):
                where = f"run {o['run']} robot {k}" if len(out) > 1 else f"robot {k}"
                print(f"{where}: {route_text(problem, k, r)}")
    if args.json:
        write_json(
            args.json, _jsonable({"format": EVALUATION_FORMAT, **problem_fields(problem), "runs": out})
        )
        print(f"wrote {args.json}")
    return 0
