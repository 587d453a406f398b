"""``python -m experiments run CONFIG [--budget smoke|quick|paper] [--out DIR]`` and friends.

``run`` expands a study config into batches (:mod:`experiments.config`), executes each with
one :func:`sine_jax.solver.solve_batch` call (seeds × λ × gridded parameters, one compile),
and appends every finished run as one JSON line to ``DIR/results.jsonl`` (flush + fsync per
batch, :mod:`experiments.store`). Re-running the same command skips finished runs by key, so
a killed run resumes without losing or duplicating results. ``report DIR`` writes the tables
and figures from the JSONL alone (:mod:`experiments.report`); ``plan CONFIG`` prints what a
run would do.

Exit status of ``run`` (:data:`EXIT`): 0 only when every planned run has a record; 1 when the
study is incomplete (``--max-minutes`` reached or batches failed; the missing runs and cells
are printed and kept in the manifest); 2 on a config error (one line on stderr, before any
solving); 3 when the results folder cannot be written (a full disk: every record written
before is intact); 130 when interrupted.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import subprocess
import sys
import time
import traceback
import warnings
from pathlib import Path

import numpy as np

from . import config as C
from .instances import build_problem
from .store import BadRecordWarning, Store, read_manifest, read_records, write_json

REPO = Path(__file__).resolve().parent.parent
RESULTS_ROOT = REPO / "experiments" / "results"
HISTORY_POINTS = 50
#: Exit status of ``python -m experiments run``: complete, incomplete (``--max-minutes``
#: reached or batches failed), a config error (before any solving), the results folder could
#: not be written (a full disk; earlier records intact), interrupted.
EXIT = {"complete": 0, "incomplete": 1, "config": 2, "write": 3, "interrupted": 130}
#: At most this many incomplete batches are named on stderr (all are in the manifest).
MISSING_SHOWN = 10


def default_out(study: C.Study) -> Path:
    """``experiments/results/<study>/<budget>/``."""
    return RESULTS_ROOT / study.name / study.budget


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _git_commit() -> str:
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True, timeout=10
        )
        dirty = subprocess.run(
            ["git", "diff", "--quiet", "HEAD", "--", "sine_jax"], cwd=REPO, timeout=10
        ).returncode
        return rev.stdout.strip() + ("+dirty" if dirty else "")
    except Exception:
        return ""


def versions() -> dict:
    """Versions of sine_jax, jax, numpy, scipy, python and the git commit."""
    import jax
    import scipy

    import sine_jax

    return {
        "sine_jax": sine_jax.__version__,
        "jax": jax.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
        "git": _git_commit(),
    }


def machine() -> dict:
    """CPU model, core counts, JAX backend and devices."""
    import jax

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        used = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        used = os.cpu_count()
    backend = jax.default_backend()
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "cores_used": used,
        "backend": backend,
        "devices": [str(d) for d in jax.devices()],
        "gpu": backend != "cpu",
        "platform": platform.platform(),
    }


def _cost(problem, n_runs: int, study: C.Study) -> float:
    """Rough work units of a batch, for the progress bar's ETA (compile ≈ a fixed cost)."""
    w = problem.n_targets / problem.n_robots
    per_it = study.n_ants * problem.n_targets * min(w, 64.0)
    return n_runs * study.n_iters * per_it + 4e7


def _history(res) -> list:
    h = np.asarray(res.history.get("best", []), dtype=float)
    if h.size == 0:
        return []
    idx = np.unique(np.linspace(0, h.size - 1, min(HISTORY_POINTS, h.size)).round().astype(int))
    return [[int(i + 1), float(h[i])] for i in idx]


def _record(study, b: C.Batch, problem, key, seed, lam, g, res, wall, n, ver, mach) -> dict:
    return {
        "key": key,
        "study": study.name,
        "kind": study.kind,
        "title": study.title,
        "budget": study.budget,
        "instance": b.spec["name"],
        "instance_spec": b.spec,
        "n_nodes": int(problem.n),
        "n_targets": int(problem.n_targets),
        "robots": int(b.robots),
        "mode": study.problem["mode"],
        "bounds": study.problem["bounds"],
        "rounding": study.problem["rounding"],
        "algorithm": b.algorithm,
        "parameters": {**b.scalars, **g, "lam": lam},
        "lam": lam,
        "seed": int(seed),
        "n_ants": study.n_ants,
        "n_iters": study.n_iters,
        "iters_run": int(res.n_iters),
        "stop_reason": res.stop_reason,
        "routes": [np.asarray(r).astype(int).tolist() for r in res.routes],
        "lengths": [float(x) for x in res.lengths],
        "total": float(res.total),
        "max": float(res.max),
        "objective": float(res.objective),
        "runtime": wall / n,
        "batch_runtime": wall,
        "batch_size": n,
        "compile_time": float(res.compile_time),
        "params_effective": {k: float(v) for k, v in res.params.items()},
        "history": _history(res),
        "solver": dict(study.solver),
        "report": study.report,
        "versions": ver,
        "machine": mach,
        "finished_at": _now(),
    }


def _load(config, budget: str, max_minutes) -> C.Study:
    """The study, or a :class:`~experiments.config.ConfigError` (nothing is written yet)."""
    if max_minutes is not None and not max_minutes > 0:  # also NaN
        raise C.ConfigError(f"--max-minutes: expected a number of minutes > 0, got {max_minutes:g}")
    try:
        return C.load(config, budget)
    except C.ConfigError:
        raise
    except (OSError, ValueError, TypeError, KeyError, AttributeError) as e:
        raise C.ConfigError(f"{config}: {type(e).__name__}: {e}") from e


def _missing(batches, done: set) -> list[dict]:
    """The batches with runs not done: instance, robots, algorithm, missing runs, runs."""
    out = []
    for b in batches:
        n = sum(r[0] not in done for r in b.runs)
        if n:
            out.append(
                {
                    "instance": b.spec["name"],
                    "robots": b.robots,
                    "algorithm": b.algorithm,
                    "missing": n,
                    "runs": len(b.runs),
                }
            )
    return out


def _plural(n: int, word: str, suffix: str = "es") -> str:
    return f"{n} {word}{suffix if n != 1 else ''}"


def missing_line(missing: list[dict], planned: int) -> str:
    """``incomplete: N of M runs missing in K batches: <instance m=.. algorithm (n of r runs)>, …``."""
    n = sum(m["missing"] for m in missing)
    cells = [
        f"{m['instance']} m={m['robots']} {m['algorithm']} ({m['missing']} of {m['runs']} runs)"
        for m in missing
    ]
    shown = ", ".join(cells[:MISSING_SHOWN])
    if len(cells) > MISSING_SHOWN:
        shown += f", and {len(cells) - MISSING_SHOWN} more (manifest.json: missing)"
    return (
        f"incomplete: {n} of {planned} runs missing in {_plural(len(missing), 'batch')}: {shown}; "
        "run the same command to resume"
    )


def run(
    config: str | Path,
    budget: str = "quick",
    out: str | Path | None = None,
    max_minutes: float | None = None,
    progress: bool = True,
) -> dict:
    """Run (or resume) a study. Returns a summary dict (also merged into ``DIR/manifest.json``).

    Raises :class:`~experiments.config.ConfigError` before any solving when the config cannot
    run (every algorithm unknown, nothing planned, an instance that cannot be built,
    ``max_minutes`` not > 0). A write that fails (a full disk) stops the study: the summary's
    ``write_error`` says why, the records written before are intact. :func:`exit_code` maps
    the summary to the exit status.
    """
    import jax

    from sine_jax import algorithms as A
    from sine_jax.solver import solve_batch

    study = _load(config, budget, max_minutes)
    out = Path(out) if out is not None else default_out(study)
    batches, skipped = C.expand(study, A.ALGORITHMS)
    if not batches and study.algorithms and len(skipped) == len(study.algorithms):
        raise C.ConfigError(
            f"{study.path.name}: no registered algorithm among {', '.join(skipped)} "
            f"(registered: {', '.join(sorted(A.ALGORITHMS))})"
        )
    planned = sum(len(b.runs) for b in batches)
    if planned == 0:
        raise C.ConfigError(f"{study.path.name}: nothing to run (no instance, team size, seed or λ)")
    t_start, started = time.perf_counter(), _now()
    errors: list = []
    written = 0
    write_error: OSError | None = None
    timed_out = interrupted = False
    with Store(out) as st:
        todo = []
        for b in batches:
            missing = [r for r in b.runs if r[0] not in st.done]
            if missing:
                todo.append((b, missing))
        # Every problem still to solve is built now: a bad instance is a config error, not a
        # failed batch an hour into the study. The costs drive the progress bar's ETA.
        costs = []
        for b, missing in todo:
            try:
                p = build_problem(b.spec, b.robots, **study.problem)
            except Exception as e:
                msg = " ".join(f"{type(e).__name__}: {e}".split())
                raise C.ConfigError(f"instance {b.spec['name']} m={b.robots}: {msg}") from e
            costs.append(_cost(p, len(missing), study))
        for a in skipped:
            print(f"note: algorithm {a!r} is not registered (yet); skipped", file=sys.stderr)
        (out / "config.toml").write_text(study.raw)
        ver, mach = versions(), machine()
        n_todo = sum(len(m) for _, m in todo)
        print(
            f"{study.name} [{budget}: {study.n_ants} ants × {study.n_iters} it, {len(study.seeds)} seeds] "
            f"→ {out}: {planned} runs planned, {planned - n_todo} done, "
            f"{n_todo} to do in {len(todo)} batches",
            file=sys.stderr,
        )
        bar = None
        if progress and todo:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=float(sum(costs)),
                unit="",
                unit_scale=True,
                dynamic_ncols=True,
                file=sys.stderr,
                bar_format="{l_bar}{bar}| {elapsed}<{remaining} {postfix}",
            )
        runs_done = 0
        cell = None
        try:
            for (b, missing), cost in zip(todo, costs):
                if max_minutes is not None and time.perf_counter() - t_start > 60 * max_minutes:
                    timed_out = True
                    break
                if (b.spec["name"], b.robots) != cell:
                    # A new instance × team: the last cell's programs (other shapes) are not
                    # reused; dropping them keeps a long run under the kernel's memory-map limit
                    # (XLA's CPU JIT maps memory per executable; ~65k maps crash the process).
                    if cell is not None:
                        jax.clear_caches()
                    cell = (b.spec["name"], b.robots)
                if bar is not None:
                    bar.set_postfix_str(
                        f"runs {runs_done}/{n_todo} · {b.spec['name']} m={b.robots} {b.algorithm}"
                    )
                seeds = [s for s in b.seeds if any(r[1] == s for r in missing)]
                want = {r[0] for r in missing}
                try:
                    problem = build_problem(b.spec, b.robots, **study.problem)
                    t0 = time.perf_counter()
                    results = solve_batch(
                        problem,
                        b.algorithm,
                        seeds=seeds,
                        lams=b.lams,
                        n_ants=study.n_ants,
                        n_iters=study.n_iters,
                        time_limit=study.time_limit,
                        **study.solver,
                        **b.scalars,
                        **b.grid,
                    )
                    wall = time.perf_counter() - t0
                except KeyboardInterrupt:
                    raise
                except Exception as e:  # one failing algorithm must not stop a long study
                    msg = f"{b.spec['name']} m={b.robots} {b.algorithm}: {type(e).__name__}: {e}"
                    errors.append(msg)
                    print(f"error: {msg}", file=sys.stderr)
                    with open(out / "errors.log", "a") as f:
                        f.write(f"{_now()} {msg}\n{traceback.format_exc()}\n")
                    if bar is not None:
                        bar.update(cost)
                    continue
                if any(r.stop_reason == "interrupted" for r in results):
                    raise KeyboardInterrupt
                runs = [r for r in b.runs if r[1] in seeds]
                if len(runs) != len(results):
                    raise RuntimeError(f"solve_batch returned {len(results)} results for {len(runs)} runs")
                recs = []
                for (key, seed, lam, g), res in zip(runs, results):
                    if (
                        res.seed != seed
                        or abs(res.params["lam"] - lam) > 1e-6
                        or any(
                            abs(res.params[k] - float(v)) > 1e-6 * max(1.0, abs(float(v)))
                            for k, v in g.items()
                        )
                    ):
                        raise RuntimeError(f"solve_batch result order does not match the grid at {key}")
                    if key in want:
                        recs.append(
                            _record(study, b, problem, key, seed, lam, g, res, wall, len(results), ver, mach)
                        )
                st.append(recs)  # all or nothing: a failed write leaves the file as it was
                written += len(recs)
                runs_done += len(missing)
                if bar is not None:
                    bar.update(cost)
        except KeyboardInterrupt:
            interrupted = True
            print("interrupted: finished batches are saved; run the same command to resume", file=sys.stderr)
        except OSError as e:  # results.jsonl or errors.log could not be written: a full disk, EIO
            write_error = e
        finally:
            if bar is not None:
                bar.close()
        done_keys = set(st.done)
    missing = _missing(batches, done_keys)
    done = planned - sum(m["missing"] for m in missing)
    reasons = []
    if interrupted:
        reasons.append("interrupted")
    if timed_out:
        reasons.append(f"max_minutes ({max_minutes:g}) reached")
    if errors:
        reasons.append(f"{_plural(len(errors), 'batch')} failed (see {out / 'errors.log'})")
    wall = time.perf_counter() - t_start
    man_path = out / "manifest.json"
    man = read_manifest(out)
    man.update(
        study=study.name,
        title=study.title,
        kind=study.kind,
        config=str(study.path),
        budget=budget,
        settings={
            "n_ants": study.n_ants,
            "n_iters": study.n_iters,
            "seeds": study.seeds,
            "time_limit": study.time_limit,
        },
        planned_runs=planned,
        done_runs=done,
        complete=not missing,
        missing=missing,
        skipped_algorithms=skipped,
        machine=mach,
        versions=ver,
    )

    def stop_reason() -> str:
        r = reasons + ([f"write failed: {write_error}"] if write_error is not None else [])
        return "; ".join(r) or ("complete" if not missing else "incomplete")

    inv = {
        "started": started,
        "ended": _now(),
        "wall_s": round(wall, 1),
        "runs_written": written,
        "stop": stop_reason(),
        "errors": errors,
    }
    man.setdefault("invocations", []).append(inv)
    man["wall_s_total"] = round(sum(i["wall_s"] for i in man["invocations"]), 1)
    try:
        write_json(man_path, man)
    except OSError as e:
        write_error = write_error or e
    stop = stop_reason()
    if write_error is not None:
        print(
            f"error: {write_error}; every record written before is intact: free space, then run the "
            "same command to resume",
            file=sys.stderr,
        )
    print(
        f"{study.name}: wrote {written} runs in {wall:.0f}s; {done}/{planned} done ({stop})", file=sys.stderr
    )
    if missing:
        print(missing_line(missing, planned), file=sys.stderr)
    return {
        "out": str(out),
        "planned": planned,
        "done": done,
        "written": written,
        "stop": stop,
        "interrupted": interrupted,
        "write_error": None if write_error is None else str(write_error),
        "missing": missing,
        "errors": errors,
        "skipped": skipped,
        "wall_s": wall,
    }


def exit_code(summary: dict) -> int:
    """The exit status of a :func:`run` summary (see :data:`EXIT`)."""
    if summary["interrupted"]:
        return EXIT["interrupted"]
    if summary["write_error"]:
        return EXIT["write"]
    if summary["errors"] or summary["done"] < summary["planned"]:
        return EXIT["incomplete"]
    return EXIT["complete"]


def plan(config: str | Path, budget: str = "quick", out: str | Path | None = None) -> None:
    """Print the batches of a study and how many of their runs are already done."""
    from sine_jax import algorithms as A

    study = _load(config, budget, None)
    out = Path(out) if out is not None else default_out(study)
    batches, skipped = C.expand(study, A.ALGORITHMS)
    done = {r["key"] for r in read_records(out)}
    print(f"{study.name} [{budget}] → {out}")
    if skipped:
        print(f"  not registered (skipped): {', '.join(skipped)}")
    total = 0
    for b in batches:
        d = sum(r[0] in done for r in b.runs)
        total += len(b.runs)
        print(f"  {b.spec['name']:>18} m={b.robots:<2} {b.algorithm:<11} {len(b.runs):4d} runs ({d} done)")
    print(
        f"  {len(batches)} batches, {total} runs, {sum(r[0] in done for b in batches for r in b.runs)} done"
    )


def _show_warning(message, category, filename, lineno, file=None, line=None, _orig=warnings.showwarning):
    if issubclass(category, BadRecordWarning):
        print(f"warning: {message}", file=sys.stderr)
    else:
        _orig(message, category, filename, lineno, file, line)


def main(argv=None) -> int:
    """Command-line entry point (``python -m experiments``); returns the exit status."""
    ap = argparse.ArgumentParser(prog="python -m experiments", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run or resume a study")
    r.add_argument("config")
    r.add_argument("--budget", default="quick", choices=list(C.BUDGETS))
    r.add_argument(
        "--out", default=None, help="results folder (default experiments/results/<study>/<budget>)"
    )
    r.add_argument(
        "--max-minutes", type=float, default=None, help="start no new batch after this many minutes (> 0)"
    )
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--report", action="store_true", help="write the report when done")
    p = sub.add_parser("plan", help="list the batches of a study")
    p.add_argument("config")
    p.add_argument("--budget", default="quick", choices=list(C.BUDGETS))
    p.add_argument("--out", default=None)
    q = sub.add_parser("report", help="tables and figures from DIR/results.jsonl")
    q.add_argument("dir")
    q.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    with warnings.catch_warnings():
        # bad lines of a results file / manifest: "warning: FILE: line N: why; skipped"
        warnings.simplefilter("always", BadRecordWarning)
        warnings.showwarning = _show_warning
        return _main(args)


def _main(args) -> int:
    try:
        if args.cmd == "run":
            import sine_jax

            sine_jax.configure()  # disk caches and XLA's CPU kernels, as the command line has them
            s = run(args.config, args.budget, args.out, args.max_minutes, progress=not args.no_progress)
            code = exit_code(s)
            if args.report and s["done"] and code != EXIT["write"]:
                from .report import report

                report(s["out"])
            return code
        if args.cmd == "plan":
            plan(args.config, args.budget, args.out)
            return 0
        from .report import report

        for path in report(args.dir, figures=not args.no_figures):
            print(path)
        return 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT["interrupted"]
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print("error: " + " ".join(str(e).split()), file=sys.stderr)
        return EXIT["config"]
    except OSError as e:  # the results folder: read-only, a full disk
        print(f"error: {e}", file=sys.stderr)
        return EXIT["write"]
