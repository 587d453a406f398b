"""``sine-jax compare``: several algorithms on one problem (same budget, same seeds); one
table, one JSON record per run, convergence and route figures. Work that finished is kept when
a later run fails or a signal stops it."""

from __future__ import annotations

import sys

import numpy as np

from .. import plotting
from .._text import text_table
from ..algorithms import ALGORITHMS
from ..solution_io import COMPARE_FORMAT, problem_fields
from ..solver import solve, solve_batch
from .base import EXIT_INTERRUPTED, UsageError, int_list
from .figures import save_routes_row, use_agg
from .options import check_algorithm_settings, for_algorithm, run_kwargs
from .outputs import fmt, result_record, write_json
from .problems import check_needs, check_outputs, make_problem, read_instance, setup


def _algorithms(args) -> list[str]:
    """``--algorithms A,B,..`` (default: every registered one)."""
    if not args.algorithms:
        return list(ALGORITHMS)
    algs = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    if not algs:
        raise UsageError("algorithms: expected at least one name")
    return algs


def _run_all(
    problem, algs: list[str], seeds: list[int], kw: dict
) -> tuple[dict[str, list], bool, str | None]:
    """Each algorithm's runs, in order, until one is interrupted or fails: the finished
    ``{algorithm: runs}``, whether a signal stopped them, the failure's message."""
    done: dict[str, list] = {}
    for a in algs:
        try:
            kwa = for_algorithm(a, kw)
            if len(seeds) == 1:
                runs = [solve(problem, a, seed=seeds[0], **kwa)]
            else:
                runs = solve_batch(problem, a, seeds=seeds, **kwa)
        except KeyboardInterrupt:  # stopped before this algorithm had a solution
            return done, True, None
        except ValueError as e:  # keep what finished; report the failure after the outputs
            return done, False, f"{a}: {e}"
        done[a] = runs
        if any(r.stop_reason == "interrupted" for r in runs):
            return done, True, None
    return done, False, None


def _row(a: str, runs: list, n_seeds: int) -> list[str]:
    """An algorithm's row: total, max and J (mean ± std over several seeds), time, iterations."""
    tot = np.array([r.total for r in runs])
    mx = np.array([r.max for r in runs])
    J = np.array([r.objective for r in runs])
    t = runs[0].runtime if n_seeds > 1 else float(np.mean([r.runtime for r in runs]))

    def ms(x):
        return fmt(float(x.mean())) if x.size == 1 else f"{x.mean():.6g} ± {x.std(ddof=1):.3g}"

    return [a, ms(tot), ms(mx), ms(J), f"{t:.1f}", str(runs[0].n_iters), runs[0].stop_reason]


def _write_outputs(args, problem, done: dict[str, list]) -> None:
    """``--json``, ``--plot`` (convergence) and ``--routes-plot`` of the finished runs."""
    if args.json:
        records = [result_record(problem, r) for rs in done.values() for r in rs]
        write_json(args.json, {"format": COMPARE_FORMAT, **problem_fields(problem), "runs": records})
        print(f"wrote {args.json}")
    if args.plot:
        use_agg()
        ax = plotting.plot_convergence(
            {a: runs for a, runs in done.items()},
            title=f"{problem.instance.name}, {problem.n_robots} robots",
        )
        plotting.savefig(ax, args.plot)
        print(f"wrote {args.plot}")
    if args.routes_plot:
        panels = []
        for a, runs in done.items():
            best = min(runs, key=lambda r: r.objective)
            panels.append((best.routes, f"{a}: total {best.total:.5g}, max {best.max:.5g}"))
        save_routes_row(args.routes_plot, problem, panels)
        print(f"wrote {args.routes_plot}")


def run(args) -> int:
    """``sine-jax compare``: several algorithms, same problem, budget and seeds; one table."""
    check_outputs(args.json, args.plot, args.routes_plot)
    inst = read_instance(args)
    check_needs(inst, args, (args.routes_plot,))
    setup()
    algs = _algorithms(args)
    seeds = int_list(args.seeds, "seeds")
    kw = run_kwargs(args)
    for a in algs:  # every algorithm's settings, before the first solve
        check_algorithm_settings(a, kw)
    problem = make_problem(args, inst)
    print(f"{problem!r}  seeds={seeds} ants={args.ants} iters={kw['n_iters']}", flush=True)
    done, interrupted, failed = _run_all(problem, algs, seeds, kw)
    rows = [_row(a, runs, len(seeds)) for a, runs in done.items()]
    print(text_table(rows, ["algorithm", "total", "max", "J", "time(s)", "iters", "stop"]))
    if interrupted:
        print(f"interrupted: {len(done)} of {len(algs)} algorithms finished or partly run", file=sys.stderr)
    if not done:
        if failed:
            raise UsageError(failed)
        return EXIT_INTERRUPTED
    _write_outputs(args, problem, done)
    if failed:
        raise UsageError(f"{failed} (the table and outputs hold the {len(done)} algorithm(s) that finished)")
    return 0
