"""Solution writers/readers: JSON and TSPLIB tours per robot.

The JSON solution format (``"format": "sine_jax.solution/1"``) holds 0-based routes as the
package uses them (depots excluded), the scores of :func:`sine_jax.objectives.evaluate`, and
whatever run information the caller passes (parameters, seed, algorithm, runtime, ...).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._files import atomic_write
from .objectives import evaluate, validate
from .problem.constraints import FIELDS
from .problem.problem import Problem, as_routes

SOLUTION_FORMAT = "sine_jax.solution/1"


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` so that a reader (or a crash) sees the old file or the whole
    new one, never a part: a temporary file in the same folder, flushed to disk, then renamed
    over ``path``. A path that exists and is not a regular file (``/dev/stdout``, a FIFO) is
    written directly. UTF-8, line ends as they are in ``text`` on every platform."""
    p = Path(path)
    if p.exists() and not p.is_file():
        with open(p, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        return p
    return atomic_write(p, lambda f: f.write(text))


# ----------------------------------------------------------------------------- JSON
def _jsonable(x: Any) -> Any:
    """numpy / tuples / non-finite floats → plain JSON values (NaN and ±inf become ``None``)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        return f if math.isfinite(f) else None
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if hasattr(x, "_asdict"):  # NamedTuple (e.g. a Params pytree)
        return _jsonable(x._asdict())
    try:
        return _jsonable(np.asarray(x).tolist())  # jax arrays and other array-likes
    except Exception:
        return repr(x)


def problem_fields(problem: Problem) -> dict:
    """The fields every JSON file of the package records about its problem: the instance (name,
    size, metric, rounding, geometry hash and, when known, the ``source`` it was read from),
    the team size, depot mode, depots (node ids, and their labels when the instance has labels)
    and the size bounds, and the fleet's constraints it sets (``service``, ``windows`` — a
    window that never closes as ``[early, null]`` —, ``demands``, ``capacity``, ``requires`` and
    ``skills`` as sorted lists of names, ``prizes``, ``required``). :func:`check_problem`
    compares them with a problem."""
    inst = problem.instance
    block = {
        "name": inst.name,
        "n": inst.n,
        "metric": inst.metric,
        "rounding": inst.rounding,
        "hash": inst.content_hash(),
    }
    if inst.meta.get("source") is not None:
        block["source"] = str(inst.meta["source"])
    if inst.meta.get("terrain_spec") is not None:
        block["terrain"] = inst.meta["terrain_spec"]
    out = {
        "instance": block,
        "n_robots": problem.n_robots,
        "mode": problem.mode,
        "depots": problem.depots,
        "min_targets": problem.min_targets,
        "max_targets": problem.max_targets,
    }
    if problem.ends != "start":
        out["ends"] = problem.ends
    if problem.speeds is not None:
        out["speeds"] = problem.speeds
    if problem.max_length is not None:
        out["max_length"] = problem.max_length
    for key in problem.constraints:  # the fleet's constraints, as the problem holds them
        value = getattr(problem, key)
        out[key] = [sorted(v) for v in value] if key in ("requires", "skills") else value
    labels = inst.meta.get("labels")
    if labels is not None and problem.robot_depots is not None:
        out["depot_labels"] = [str(labels[int(d)]) for d in problem.robot_depots]
    return _jsonable(out)


def problem_constraints(rec: dict) -> dict:
    """The :class:`~sine_jax.Problem` keywords of the fleet's constraints a record of
    :func:`problem_fields` holds (``{}`` for none): what rebuilds its problem with the instance,
    team and depots (a window's ``null`` closing read back as ``inf``)."""
    out = {k: rec[k] for k in FIELDS if rec.get(k) is not None}
    if "windows" in out:
        try:
            out["windows"] = [[a, math.inf if b is None else b] for a, b in out["windows"]]
        except (TypeError, ValueError):
            raise ValueError(f"windows: expected [early, late] pairs, got {out['windows']!r}"[:300]) from None
    return out


def check_problem(rec: dict, problem: Problem, where: str) -> None:
    """Raise ``ValueError`` when the record's problem fields (:func:`problem_fields`) differ
    from ``problem``'s: node count, geometry hash, team size, depots, size bounds, ends, speeds,
    ranges or the fleet's constraints."""
    inst = rec.get("instance", {})
    if not isinstance(inst, dict):
        raise ValueError(f"{where}: instance: expected an object, got {inst!r}")
    if inst.get("n") != problem.n:
        raise ValueError(f"{where}: instance.n: file has {inst.get('n')} nodes, the problem {problem.n}")
    want = problem_fields(problem)
    h = want["instance"]["hash"]
    if inst.get("hash") not in (None, h):
        raise ValueError(f"{where}: instance.hash: {inst.get('hash')!r} does not match the problem's {h!r}")
    for key in ("n_robots", "depots", "min_targets", "max_targets", "ends", "speeds", "max_length", *FIELDS):
        if rec.get(key) != want.get(key) and (key in rec or key in want):
            raise ValueError(f"{where}: {key}: the file has {rec.get(key)!r}, the problem {want.get(key)!r}")


def solution_dict(
    problem: Problem,
    routes: Sequence,
    lam: float = 1.0,
    mu: float = 0.0,
    parameters: dict | None = None,
    seed: int | None = None,
    **info,
) -> dict:
    """The JSON-ready record of a solution (validated and scored by ``sine_jax.evaluate``):
    :func:`problem_fields`, the routes (0-based node ids; ``route_labels`` too when the
    instance has labels), per-robot lengths (and times when the robots have speeds, dwell times
    or windows; the waiting for windows, the loads with demands, the rewards collected with
    prizes), total, max, ``J(λ, μ)``, and ``info``."""

    ev = evaluate(problem, routes, lam=lam, mu=mu)
    rs = as_routes(routes)
    out = {"format": SOLUTION_FORMAT, **problem_fields(problem), "routes": [r.tolist() for r in rs]}
    labels = problem.instance.meta.get("labels")
    if labels is not None:
        out["route_labels"] = [[str(labels[int(v)]) for v in r] for r in rs]
    out.update(
        {
            "lengths": ev.lengths.tolist(),
            **({"times": ev.times.tolist()} if _timed(problem) and ev.times is not None else {}),
            **({"waiting": ev.waiting.tolist()} if ev.waiting is not None else {}),
            **({"loads": ev.loads.tolist()} if ev.loads is not None else {}),
            **({"prize": ev.prize} if problem.prizes is not None else {}),
            "total": ev.total,
            "max": ev.max,
            "objective": ev.objective,
            "overlap": ev.overlap,
            "lam": ev.lam,
            "mu": ev.mu,
            "parameters": dict(parameters) if parameters is not None else {},
            "seed": seed,
        }
    )
    clash = set(info) & set(out)
    if clash:
        raise ValueError(f"info: keys {sorted(clash)} are reserved by the solution format")
    out.update(info)
    return _jsonable(out)


def _timed(problem: Problem) -> bool:
    """Route times differ from lengths: speeds, dwell times or windows."""
    return problem.speeds is not None or problem.service is not None or problem.windows is not None


def result_fields(result) -> dict:
    """The solution-format keywords of a :class:`~sine_jax.solver.Result`: its routes, the run's
    λ and μ, parameters, seed, algorithm, budget, timing, stop reason and history."""
    return dict(
        routes=result.routes,
        lam=result.params.get("lam", 0.5),
        mu=result.params.get("mu", 0.0),
        parameters=result.params,
        seed=result.seed,
        algorithm=result.algorithm,
        runtime=result.runtime,
        compile_time=result.compile_time,
        n_iters=result.n_iters,
        stop_reason=result.stop_reason,
        history={k: _history_list(v) for k, v in result.history.items()},
    )


def _history_list(values) -> list:
    """A history column as JSON: numbers as floats (``inf`` is written as ``null``), phase
    names as strings."""
    v = np.asarray(values)
    return [str(x) for x in v] if v.dtype.kind in "US" else [float(x) for x in v]


def write_solution_json(path: str | os.PathLike, problem: Problem, routes, **kw) -> dict:
    """Write a solution as JSON: routes, lengths, total, max, objective, overlap, parameters, seed.

    Args:
      path: output file (parent folders are created).
      problem: the problem the routes solve.
      routes: ``m`` 0-based target arrays (depots excluded), validated before writing — or a
        :class:`~sine_jax.solver.Result`, whose λ, μ, seed, algorithm and settings are recorded
        with it (:func:`result_fields`; ``kw`` overrides them).
      **kw: :func:`solution_dict`'s keywords: ``lam``, ``mu`` (the file records ``J(λ, μ)``),
        ``parameters``, ``seed``, and more JSON-able fields (``algorithm``, ``runtime`` ...).
    Returns:
      the dictionary written.
    Raises:
      ValueError: the routes are infeasible, or ``info`` reuses a reserved key.
    """
    if hasattr(routes, "routes") and hasattr(routes, "params"):  # a Result
        kw = {**result_fields(routes), **kw}
        routes = kw.pop("routes")
    rec = solution_dict(problem, routes, **kw)
    atomic_write_text(path, json.dumps(rec, indent=1, allow_nan=False) + "\n")
    return rec


def _load(path: str | os.PathLike) -> tuple[Path, Any]:
    p = Path(path)
    try:
        return p, json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"{p}: not valid JSON ({e})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a text file") from None


def _solution(rec: Any, where: str, problem: Problem | None) -> dict:
    """A solution record with ``routes`` as int64 arrays and ``lengths`` as a float array.
    With ``problem`` it must match it (:func:`check_problem`), its routes must solve it, and
    its scores are those of its routes, recomputed (a file edited by hand says what its
    routes are worth). ``ValueError`` naming ``where`` and the field otherwise."""
    if not isinstance(rec, dict) or not isinstance(rec.get("routes"), list):
        got = rec.get("routes") if isinstance(rec, dict) else rec
        raise ValueError(f"{where}: routes: expected a list of routes, got {got!r}")
    rec = dict(rec)
    try:
        rec["routes"] = as_routes(rec["routes"])
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
    try:
        rec["lengths"] = np.asarray(rec.get("lengths", []), dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: lengths: expected a list of numbers, got {rec['lengths']!r}") from None
    if problem is not None:
        check_problem(rec, problem, where)
        try:
            ev = evaluate(problem, rec["routes"], lam=rec.get("lam", 1.0), mu=rec.get("mu", 0.0))
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
        scores = {"lengths": ev.lengths, "total": ev.total, "max": ev.max, "objective": ev.objective}
        rec.update(scores, overlap=ev.overlap, lam=ev.lam, mu=ev.mu)
        extra = {"times": ev.times if _timed(problem) else None, "waiting": ev.waiting, "loads": ev.loads}
        rec.update({k: np.asarray(v) for k, v in extra.items() if v is not None})
        if problem.prizes is not None:
            rec["prize"] = ev.prize
    return rec


def read_solution_json(path: str | os.PathLike, problem: Problem | None = None) -> dict:
    """Read a file of :func:`write_solution_json` (or ``sine-jax solve --json``).

    Args:
      path: the JSON file.
      problem: when given, the routes are validated against it, and the instance's size and
        geometry hash, the team size, the depots and the size bounds must match the file's;
        the scores returned (``lengths``, ``total``, ``max``, ``objective``, ``overlap``, under
        the file's ``lam`` / ``mu``) are then those of the routes, recomputed, whatever the
        file says (a file edited by hand).
    Returns:
      the record, with ``routes`` as a list of int64 arrays and ``lengths`` as a float array.
    Raises:
      ValueError: not a solution file, or it does not match ``problem``.
    """
    p, rec = _load(path)
    if not isinstance(rec, dict) or rec.get("format") != SOLUTION_FORMAT:
        got = rec.get("format") if isinstance(rec, dict) else type(rec).__name__
        raise ValueError(f"{p}: format: expected {SOLUTION_FORMAT!r}, got {got!r}")
    return _solution(rec, str(p), problem)


FRONT_FORMAT = "sine_jax.front/1"
FRONT2_FORMAT = "sine_jax.front/2"
COMPARE_FORMAT = "sine_jax.compare/1"
INFO_FORMAT = "sine_jax.info/1"
EVALUATION_FORMAT = "sine_jax.evaluation/1"
FORMATS = (SOLUTION_FORMAT, FRONT_FORMAT, FRONT2_FORMAT, COMPARE_FORMAT, EVALUATION_FORMAT, INFO_FORMAT)


def front_dict(problem: Problem, algorithm: str, front: Sequence, runs: Sequence) -> dict:
    """The JSON record of a λ-sweep (``sine-jax pareto --json``): :func:`problem_fields`, the
    algorithm, and the non-dominated ``front`` and all ``runs`` as :class:`~sine_jax.pareto.
    ParetoPoint` records (λ, seed, total, max, J, routes)."""

    def point(p) -> dict:
        return {
            "lam": p.lam,
            "seed": p.seed,
            "total": p.total,
            "max": p.max,
            "objective": p.objective,
            "routes": [np.asarray(r).tolist() for r in p.routes],
        }

    out = {"format": FRONT_FORMAT, **problem_fields(problem), "algorithm": algorithm}
    out.update(front=[point(p) for p in front], runs=[point(p) for p in runs])
    return _jsonable(out)


#: The relative difference allowed between a front file's recorded total / max and the
#: float64 re-scoring of its routes.
FRONT_SCORE_RTOL = 1e-6


def front2_dict(problem: Problem, points: Sequence[dict], meta: dict | None = None) -> dict:
    """The JSON record of a trade-off front (``sine_jax.front/2``, :meth:`sine_jax.Front.to_json`):
    :func:`problem_fields`, ``meta`` (how the front was made) and ``points``, one object per
    point with its ``total`` and ``max`` (the problem's own length units), ``lam``, ``eps``
    (``null`` when not used), ``seed``, ``source``, any other JSON scalar fields it has, and
    ``routes`` (0-based target ids, depots excluded; validated against ``problem``)."""
    out = []
    for i, pt in enumerate(points):
        try:
            rs = validate(problem, pt["routes"])
        except ValueError as e:
            raise ValueError(f"points[{i}].{e}") from None
        out.append({**{k: v for k, v in pt.items() if k != "routes"}, "routes": [r.tolist() for r in rs]})
    rec = {"format": FRONT2_FORMAT, **problem_fields(problem), "meta": dict(meta or {}), "points": out}
    return _jsonable(rec)


def _number(pt: dict, key: str, where: str, lo: float = 0.0, optional: bool = False) -> float | None:
    """``pt[key]`` as a finite float ``>= lo`` (``None`` allowed when ``optional``)."""
    v = pt.get(key)
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
        raise ValueError(f"{where}.{key}: expected a finite number >= {lo:g}, got {v!r}")
    return float(v)


def front_point(pt: Any, where: str, problem: Problem | None = None) -> dict:
    """A checked point of a front file (:func:`front2_dict`): ``total``, ``max`` finite numbers
    ``>= 0``; ``lam`` in ``[0, 1]`` or ``None``; ``eps`` ``> 0`` or ``None``; ``seed`` an
    integer; ``source`` a string; ``routes`` as int64 arrays. With ``problem`` the routes are
    validated and re-scored, and the recorded total and max must match the re-scoring (relative
    :data:`FRONT_SCORE_RTOL`). Raises ``ValueError`` naming ``where`` and the field."""
    if not isinstance(pt, dict) or not isinstance(pt.get("routes"), list):
        raise ValueError(f"{where}: expected a point with routes, got {pt!r}")
    out = dict(pt)
    out["total"], out["max"] = _number(pt, "total", where), _number(pt, "max", where)
    lam = _number(pt, "lam", where, optional=True)
    if lam is not None and lam > 1.0:
        raise ValueError(f"{where}.lam: expected a number in [0, 1] or null, got {lam!r}")
    out["lam"] = lam
    eps = _number(pt, "eps", where, optional=True)
    if eps == 0.0:
        raise ValueError(f"{where}.eps: expected a number > 0 or null, got {eps!r}")
    out["eps"] = eps
    seed = pt.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"{where}.seed: expected an integer, got {seed!r}")
    if not isinstance(pt.get("source", ""), str):
        raise ValueError(f"{where}.source: expected a string, got {pt['source']!r}")
    try:
        out["routes"] = as_routes(pt["routes"]) if problem is None else validate(problem, pt["routes"])
    except ValueError as e:
        raise ValueError(f"{where}.{e}") from None
    if problem is not None:
        ev = evaluate(problem, out["routes"], check=False)
        for key, got in (("total", ev.total), ("max", ev.max)):
            if not math.isclose(out[key], got, rel_tol=FRONT_SCORE_RTOL, abs_tol=1e-9):
                raise ValueError(f"{where}.{key}: the file has {out[key]!r}, its routes give {got!r}")
    return out


def read_json(path: str | os.PathLike, problem: Problem | None = None) -> dict:
    """Read any JSON file the package or its command line writes, by its ``format``:

    * ``sine_jax.solution/1`` — as :func:`read_solution_json`;
    * ``sine_jax.compare/1`` — ``runs``: solution records;
    * ``sine_jax.front/1`` — ``front`` and ``runs``: points with ``routes`` as int64 arrays;
    * ``sine_jax.front/2`` — ``meta`` and ``points``, each checked by :func:`front_point`;
    * ``sine_jax.evaluation/1`` — ``runs`` of ``sine-jax evaluate --json``, likewise;
    * ``sine_jax.info/1`` — the instance summary of ``sine-jax info --json``, as written.

    With ``problem`` every route set is validated against it and the recorded problem fields
    must match (:func:`check_problem`). Raises ``ValueError`` naming the file and field.
    """
    p, rec = _load(path)
    fmt = rec.get("format") if isinstance(rec, dict) else None
    if fmt not in FORMATS:
        raise ValueError(f"{p}: format: expected one of {FORMATS}, got {fmt!r}")
    if fmt == SOLUTION_FORMAT:
        return _solution(rec, str(p), problem)
    if fmt == INFO_FORMAT:
        return rec
    if problem is not None and fmt != COMPARE_FORMAT:  # a compare file's runs carry their own
        check_problem(rec, problem, str(p))
    if fmt == FRONT2_FORMAT:
        return _front2(rec, p, problem)
    keys = ("front", "runs") if fmt == FRONT_FORMAT else ("runs",)
    for key in keys:
        items = rec.get(key)
        if not isinstance(items, list):
            raise ValueError(f"{p}: {key}: expected a list, got {items!r}")
        if fmt == COMPARE_FORMAT:
            rec[key] = [_solution(r, f"{p}: {key}[{i}]", problem) for i, r in enumerate(items)]
            continue
        for i, pt in enumerate(items):
            if not isinstance(pt, dict) or not isinstance(pt.get("routes"), list):
                raise ValueError(f"{p}: {key}[{i}]: expected a point with routes, got {pt!r}")
            pt["routes"] = as_routes(pt["routes"])
            if problem is not None:
                validate(problem, pt["routes"])
    return rec


def _front2(rec: dict, p: Path, problem: Problem | None) -> dict:
    """A ``sine_jax.front/2`` record with every point checked (:func:`front_point`)."""
    if not isinstance(rec.get("meta", {}), dict):
        raise ValueError(f"{p}: meta: expected an object, got {rec['meta']!r}")
    items = rec.get("points")
    if not isinstance(items, list):
        raise ValueError(f"{p}: points: expected a list, got {items!r}")
    rec["points"] = [front_point(pt, f"{p}: points[{i}]", problem) for i, pt in enumerate(items)]
    return rec


# ----------------------------------------------------------------------------- TSPLIB tours
def write_tours(
    directory: str | os.PathLike, problem: Problem, routes: Sequence, prefix: str | None = None
) -> list[Path]:
    """Write one TSPLIB ``TOUR`` file per robot: ``{prefix}.robot{k}.tour``.

    Each file lists 1-based node ids, the robot's depot first when there is one, ends with
    ``-1`` and ``EOF``. ``DIMENSION`` is the instance's node count, as in TSPLIB tour files
    (the tour itself visits only that robot's nodes; the ``COMMENT`` gives its size and length).
    :func:`sine_jax.load_tour` reads them back (0-based, depot first).

    Args:
      directory: output folder (created).
      problem: the problem (gives the depots).
      routes: ``m`` 0-based target arrays (validated).
      prefix: file-name prefix; defaults to the instance name.
    Returns:
      the ``m`` paths written, in robot order.
    """
    ev = evaluate(problem, routes)
    rs = as_routes(routes)
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    prefix = prefix or problem.instance.name
    ends = problem.robot_ends
    paths = []
    for k, r in enumerate(rs):
        nodes = problem.route_nodes(k, r)
        open_path = ends is not None and ends[k] < 0
        # a tour file's cycle closes by itself: drop the repeated start (an open path has none)
        if ends is None or ends[k] == nodes[0]:
            nodes = nodes[:-1]
        name = f"{prefix}.robot{k}"
        shape = ", an open path" if open_path else ""
        lines = [
            f"NAME : {name}.tour",
            f"COMMENT : robot {k} of {problem.n_robots} on {problem.instance.name}, "
            f"{nodes.size} nodes{shape}, length {ev.lengths[k]:.17g}",
            "TYPE : TOUR",
            f"DIMENSION : {problem.n}",
            "TOUR_SECTION",
            *(str(int(v) + 1) for v in nodes),
            "-1",
            "EOF",
        ]
        paths.append(atomic_write_text(d / f"{name}.tour", "\n".join(lines) + "\n"))
    return paths
