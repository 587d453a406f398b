"""Live peers for the benchmarks: LKH-3's mTSP (one depot, MINMAX / MINSUM), HGS-CVRP (one depot,
capacities, least total) and PyVRP's iterated local search under an ε-constraint (least total,
every route at most ε), each run to a wall-time budget and re-scored in float64 by
:func:`sine_jax.evaluate`.

    run = lkh3_mtsp(prob, "MINMAX", seconds=7.5, seed=0, binary="~/.cache/lkh3/LKH-3.0.8/LKH")
    run = hgs_cvrp(prob, seconds=7.5, seed=0)                 # least total, capacity = max_targets
    run = pyvrp_eps(prob, eps=None, seconds=7.5, seed=0)      # least total (no ε)
    run = pyvrp_eps(prob, eps=1234.5, seconds=7.5, seed=0)    # least total, every route <= ε

All return a :class:`PeerRun` and never raise for a peer's failure: a missing binary, a problem
the peer cannot express, a crash, no feasible solution or a solution that breaks ε or the size
bounds is a run with that ``status`` (a row for the store), not an exception.

LKH-3 (3.0.8; research/peers.md): the binary's path is given (``--lkh``, default ``$LKH3_BIN``);
its sources and build stay outside the repository (``benchmarks/build_lkh3.sh SRC`` builds it
into ``~/.cache/sine_jax/lkh3`` and prints the path; checked: eil51, m = 3, MINMAX, 10 s →
159.57, the published value). The problem goes as an EXPLICIT FULL_MATRIX of
the float distances over ``[depot] + targets`` scaled by a power of ten so the longest edge is in
``[1e5, 1e6)`` and rounded (LKH-3 keeps ``M = INT_MAX / 2 / PRECISION`` ≈ 1.07e7 for the depot
copies, so edges stay well below that; not ``EUC_2D`` coordinates: elkai's LKH-3.0.8 sources,
which ``build_lkh3.sh`` builds, read ``NODE_COORD_SECTION`` from their in-memory buffer only, and
as float32; the matrix costs LKH-3 time at scale — 135 MB written in ~50 s at 4 461 nodes on the
loaded 2-core machine, inside its budget); ``SPECIAL`` (Helsgaun's mTSP setting), ``RUNS = 1``,
``SALESMEN = m``, ``DEPOT = 1``, ``MTSP_MIN_SIZE`` / ``MTSP_MAX_SIZE`` when the problem has size
bounds, ``SEED = seed + 1`` (LKH-3 reads 0 as "from the clock"). ``TIME_LIMIT`` and
``TOTAL_TIME_LIMIT`` count CPU seconds (the total from before the problem is read, so the ascent
is inside it), so both are set to the budget less the wall time already spent writing the files,
and the process wall time is what is reported. The binary must print the best tour between
``TOUR_SECTION`` and ``-1`` (the plain main the build notes describe does; the distribution's
``LKH`` main writes ``TOUR_FILE`` instead, which is read when given). It has one depot: problems
with per-robot depots, or size bounds that differ between robots, are "not applicable".

HGS-CVRP (Vidal's C++ hybrid genetic search with SWAP*, through ``hygese`` in the ``bench``
extra; research/peers.md): the float64 distances over ``[depot] + targets`` (the depot must be
index 0; no rounding), unit demands, ``vehicle_capacity = max_targets`` (``n_targets`` when the
problem has no bounds), ``num_vehicles = m`` (a fleet limit: fewer routes are padded with empty
ones, which :func:`sine_jax.evaluate` refuses when every robot must visit a target), HGS's
default parameters, ``seed = seed``. ``timeLimit`` counts CPU seconds from the start of the C
call, so it is set to the budget less the wall time already spent and a ``slack`` for starting
the process; the run is a child process (a crash of the C library is a row, not the end of the
panel) and its wall time, process start included, is what is reported. It has one depot and no
minimum sizes above 1: other problems are "not applicable".

PyVRP ILS (``pyvrp >= 0.13``: an iterated local search, not the genetic algorithm): ``m``
vehicles, one vehicle type per depot (``num_available`` = robots there, start = end = that
depot); unit demands and capacity = ``max_targets`` when the problem has size bounds, no load
dimension otherwise; ``max_distance = ⌊ε·s⌋`` with distances scaled by ``s`` so the longest edge is
1e4 (PyVRP caps its penalty per unit of excess at 1e5; larger scales let a detour outweigh it,
research/peers.md). ``PenaltyBoundWarning`` is left visible (and counted in the run's ``info``).
Every robot must visit at least one target (sine_jax's model) and PyVRP would leave vehicles idle
when that saves distance, so each target→target edge carries a *duration* of ``B = 2·1e4 + 10`` at
``unit_duration_cost = 1``: a route that serves ``c`` targets costs ``B·(c − 1)``, i.e. every used
vehicle earns ``B`` back (with optional targets every prize is raised by ``B``, so that a visited
target's ``B`` is paid back and only the vehicle's remains). By the triangle inequality one more
used vehicle costs at most twice the longest edge in distance (serve one target alone from that
vehicle's depot), so with ``B`` above that the least cost uses every vehicle and, among such
solutions, has the least distance. ``duration`` is not otherwise constrained (no shift limit, no
time windows), and ε is on ``max_distance``. Where the capacities already force every vehicle into
use (``n_targets > (m − 1)·max_targets``, or demands above the fleet's capacity less its smallest:
one vehicle fewer cannot carry them all) there is no bonus (zero durations, no duration cost): the
bonus costs PyVRP about 3× its iterations per second (st70, 2 per-robot depots, capacity 34: 1 296
against 4 473 iterations in 4 s). The reported total and max are the float64 re-score.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Environment variable naming the LKH-3 binary when ``--lkh`` is not given.
LKH3_ENV = "LKH3_BIN"
#: Names of the peers in tables and stores.
LKH3 = "LKH-3"
HGS = "HGS-CVRP"
PYVRP = "PyVRP ILS"
#: Run statuses. ``ok``: feasible and re-scored; ``infeasible``: the peer's answer breaks ε, the
#: size bounds or the partition (or it found none); ``failed``: the peer crashed or timed out;
#: ``unavailable``: the peer is not installed here; ``not applicable``: the peer cannot express
#: the problem (LKH-3 and HGS-CVRP and per-robot depots).
STATUSES = ("ok", "infeasible", "failed", "unavailable", "not applicable")


@dataclass
class PeerRun:
    """One peer run: what it was asked, how long it took, what it returned (re-scored)."""

    solver: str
    objective: str  # "MINMAX", "MINSUM" (LKH-3) or "eps" (PyVRP: least total, max <= eps)
    eps: float | None
    budget: float  # the wall seconds it was given
    limit: float | None = None  # what was passed to the peer (LKH-3 CPU seconds, PyVRP wall)
    wall: float = 0.0  # measured wall seconds: files / model, the solve, reading the answer
    status: str = "failed"
    routes: list | None = None  # m int64 target arrays (depots excluded)
    total: float | None = None
    max: float | None = None
    error: str = ""
    info: dict = field(default_factory=dict)

    def record(self) -> dict:
        """A JSON-ready dict (routes as lists of ints)."""
        return {
            "solver": self.solver,
            "objective": self.objective,
            "eps": self.eps,
            "budget": self.budget,
            "limit": self.limit,
            "wall": self.wall,
            "status": self.status,
            "total": self.total,
            "max": self.max,
            "routes": None if self.routes is None else [[int(x) for x in r] for r in self.routes],
            "error": self.error,
            "info": self.info,
        }


def lkh3_binary(path: str | os.PathLike | None = None) -> str | None:
    """The LKH-3 executable: ``path``, else ``$LKH3_BIN``; ``None`` when it is not an executable."""
    p = os.fspath(path) if path else os.environ.get(LKH3_ENV, "")
    if not p:
        return None
    p = os.path.expanduser(p)
    return p if os.path.isfile(p) and os.access(p, os.X_OK) else None


def lkh3_scale(dist: np.ndarray) -> float:
    """A power of ten that puts the longest edge in ``[1e5, 1e6)``."""
    return 10.0 ** (5 - math.floor(math.log10(max(float(np.max(dist)), 1e-12))))


def pyvrp_scale(dist: np.ndarray) -> float:
    """The factor that makes the longest edge 1e4 (research/peers.md: PyVRP's penalty cap)."""
    return 1e4 / max(float(np.max(dist)), 1e-12)


def lkh3_applicable(prob) -> str:
    """``""`` when LKH-3's mTSP can take ``prob``, else why not."""
    deps = prob.robot_depots
    if deps is None or len(set(deps.tolist())) != 1:
        return "LKH-3's mTSP has one depot; this problem has per-robot depots"
    if getattr(prob, "ends", "start") != "start":
        return "LKH-3's mTSP routes return to the depot; this problem has other ends"
    lo, hi = prob.bounds
    if len(set(lo.tolist())) > 1 or len(set(hi.tolist())) > 1:
        return "LKH-3 takes one MTSP_MIN_SIZE / MTSP_MAX_SIZE for all salesmen; the bounds differ"
    return ""


def rescore(run: PeerRun, prob, eps: float | None = None, tol: float = 0.0) -> PeerRun:
    """Re-score ``run.routes`` with :func:`sine_jax.evaluate` (float64; it checks the partition,
    the depots and the size bounds) and settle ``status``: ``infeasible`` when the check fails
    or the longest route exceeds ``eps + tol`` (``tol``: the rounding the peer's integer
    distances allow), else ``ok`` unless the peer itself reported it infeasible. An infeasible
    answer keeps its (unchecked) scores for the row."""
    import sine_jax as sj

    if run.routes is None:
        return run
    problems = []
    try:
        ev = sj.evaluate(prob, run.routes)
    except ValueError as e:
        problems.append(f"sine_jax.evaluate: {e}")
        try:
            ev = sj.evaluate(prob, run.routes, check=False)
        except (ValueError, IndexError):
            ev = None
    if ev is not None:
        run.total, run.max = float(ev.total), float(ev.max)
    if eps is not None and run.max is not None and run.max > eps + tol:
        problems.append(f"longest route {run.max:.6g} > eps {eps:.6g} (+ rounding {tol:.3g})")
    if problems:
        run.status = "infeasible"
        run.error = "; ".join([run.error, *problems] if run.error else problems)
    elif run.status != "infeasible":
        run.status = "ok"
    return run


# ------------------------------------------------------------------------------ LKH-3
def _lkh3_problem(prob, path: Path) -> float:
    """Write the EXPLICIT FULL_MATRIX problem over ``[depot] + targets``; returns the scale."""
    dep = int(prob.robot_depots[0])
    nodes = np.concatenate([[dep], np.asarray(prob.targets, dtype=np.int64)])
    d = prob.instance.dist[np.ix_(nodes, nodes)]
    s = lkh3_scale(d)
    D = np.rint(d * s).astype(np.int64)
    with path.open("w") as f:
        f.write(
            f"NAME : sine_jax\nTYPE : TSP\nDIMENSION : {len(nodes)}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
            "EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n"
        )
        for row in D:  # row by row: a 4 461-node matrix as one list of Python ints is ~0.7 GB
            f.write(" ".join(map(str, row.tolist())) + "\n")
        f.write("EOF\n")
    return s


def _lkh3_par(prob, objective: str, limit: float, seed: int, folder: Path) -> Path:
    lines = [
        f"PROBLEM_FILE = {folder / 'problem.tsp'}",
        "SPECIAL",
        "RUNS = 1",
        "MAX_TRIALS = 1000000000",
        f"TIME_LIMIT = {limit:.3f}",
        f"TOTAL_TIME_LIMIT = {limit:.3f}",
        f"SALESMEN = {prob.n_robots}",
        "DEPOT = 1",
        f"MTSP_OBJECTIVE = {objective}",
        f"SEED = {int(seed) + 1}",
        "TRACE_LEVEL = 1",
        f"TOUR_FILE = {folder / 'best.tour'}",
    ]
    if prob.has_bounds:
        lo, hi = prob.bounds
        lines += [f"MTSP_MIN_SIZE = {int(lo[0])}", f"MTSP_MAX_SIZE = {int(hi[0])}"]
    par = folder / "problem.par"
    par.write_text("\n".join(lines) + "\n")
    return par


def _lkh3_tour(stdout: str, tour_file: Path) -> list[int]:
    """The node ids of the printed tour (``TOUR_SECTION`` … ``-1``), else of ``TOUR_FILE``."""
    for text in (stdout, tour_file.read_text() if tour_file.is_file() else ""):
        ids, inside = [], False
        for line in text.splitlines():
            tok = line.strip()
            if tok == "TOUR_SECTION":
                inside, ids = True, []
            elif inside:
                if tok == "-1" or tok == "EOF":
                    break
                if tok:
                    ids.append(int(tok))
        if ids:
            return ids
    raise RuntimeError("LKH-3 printed no tour (TOUR_SECTION … -1) and wrote no TOUR_FILE")


def lkh3_decode(ids: list[int], prob) -> list[np.ndarray]:
    """Routes of an LKH-3 mTSP tour over ``[depot] + targets``: id 1 is the depot, ids above
    ``n_targets + 1`` its copies (one per further salesman); the tour is split at both."""
    targets = np.asarray(prob.targets, dtype=np.int64)
    n1 = len(targets) + 1
    if 1 in ids:
        k = ids.index(1)
        ids = ids[k:] + ids[:k]
    routes, cur = [], None
    for i in ids:
        if i == 1 or i > n1:
            if cur is not None:
                routes.append(cur)
            cur = []
        else:
            if cur is None:
                cur = []
            cur.append(int(targets[i - 2]))
    if cur is not None:
        routes.append(cur)
    if len(routes) != prob.n_robots:
        raise RuntimeError(f"LKH-3's tour has {len(routes)} routes, expected {prob.n_robots}")
    return [np.asarray(r, dtype=np.int64) for r in routes]


def lkh3_mtsp(
    prob, objective: str, seconds: float, seed: int, binary: str | None, slack: float = 0.05
) -> PeerRun:
    """LKH-3's mTSP with ``MTSP_OBJECTIVE = objective`` (``"MINMAX"`` or ``"MINSUM"``) to about
    ``seconds`` of wall time; see the module docstring. ``slack``: the wall seconds expected
    beyond LKH-3's CPU limit (starting the process, reading its answer, CPU contention), taken
    off the limit."""
    if objective not in ("MINMAX", "MINSUM"):
        raise ValueError(f"objective: 'MINMAX' or 'MINSUM', got {objective!r}")
    run = PeerRun(LKH3, objective, None, float(seconds))
    why = lkh3_applicable(prob)
    if why:
        run.status, run.error = "not applicable", why
        return run
    if binary is None:
        run.status = "unavailable"
        run.error = f"no LKH-3 binary (pass --lkh PATH or set ${LKH3_ENV})"
        return run
    t0 = time.perf_counter()
    folder = Path(tempfile.mkdtemp(prefix="lkh3_"))
    try:
        s = _lkh3_problem(prob, folder / "problem.tsp")  # inside the budget
        limit = max(seconds - (time.perf_counter() - t0) - slack, 0.1 * seconds)
        par = _lkh3_par(prob, objective, limit, seed, folder)
        run.limit = limit
        try:
            out = subprocess.run(
                [binary, str(par)],
                capture_output=True,
                text=True,
                timeout=3 * seconds + 60,
                cwd=folder,
            )
        except subprocess.TimeoutExpired:
            run.wall = time.perf_counter() - t0
            run.error = f"LKH-3 did not stop within {3 * seconds + 60:g} s"
            return run
        try:
            routes = lkh3_decode(_lkh3_tour(out.stdout, folder / "best.tour"), prob)
        except (RuntimeError, ValueError) as e:
            run.wall = time.perf_counter() - t0
            tail = (out.stderr or out.stdout)[-300:].strip()
            run.error = f"{e}; exit {out.returncode}; {tail}"
            return run
        run.wall = time.perf_counter() - t0
        run.routes, run.status = routes, "ok"
        info = {"scale": s, "returncode": out.returncode}
        for line in out.stdout.splitlines():
            if line.startswith("Preprocessing time"):
                info["preprocessing_cpu_s"] = float(line.split("=")[1].split()[0])
            elif line.startswith("PENALTY") or line.startswith("COST"):
                info[line.split()[0].lower()] = int(line.split()[1])
        run.info = info
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return rescore(run, prob)


# ------------------------------------------------------------------------------ HGS-CVRP
def hgs_applicable(prob) -> str:
    """``""`` when HGS-CVRP (one depot, one capacity, least total) can take ``prob``, else why not."""
    deps = prob.robot_depots
    if deps is None or len(set(deps.tolist())) != 1:
        return "HGS-CVRP has one depot; this problem has per-robot depots"
    if getattr(prob, "ends", "start") != "start":
        return "HGS-CVRP's routes return to the depot; this problem has other ends"
    if prob.max_length is not None or prob.speeds is not None:
        return "HGS-CVRP (as run here) takes no per-robot speeds or route-length limits"
    lo, hi = prob.bounds
    if len(set(hi.tolist())) > 1 or int(lo.max()) > 1:
        return "HGS-CVRP takes one vehicle capacity and no minimum route size above 1"
    return ""


def hgs_routes(paths: list[list[int]], prob) -> list[np.ndarray]:
    """Our routes from HGS-CVRP's client paths over ``[depot] + targets`` (clients ``1 … N``),
    padded with empty routes up to ``m`` (more than ``m`` are kept: the check refuses them)."""
    targets = np.asarray(prob.targets, dtype=np.int64)
    routes = [targets[np.asarray(p, dtype=np.int64) - 1] for p in paths]
    routes += [np.zeros(0, dtype=np.int64)] * (prob.n_robots - len(routes))
    return routes


def _hgs_worker(folder: Path) -> None:  # pragma: no cover - runs in the child process
    """The child process of :func:`hgs_cvrp`: solve ``folder/dist.npy`` with ``folder/job.json``,
    write ``folder/out.json``."""
    from hygese import AlgorithmParameters, Solver

    job = json.loads((folder / "job.json").read_text())
    d = np.load(folder / "dist.npy")
    demands = np.ones(len(d))
    demands[0] = 0.0
    t0 = time.perf_counter()
    sol = Solver(AlgorithmParameters(timeLimit=job["limit"], seed=job["seed"]), verbose=False).solve_cvrp(
        {
            "distance_matrix": d,
            "demands": demands,
            "vehicle_capacity": job["capacity"],
            "num_vehicles": job["m"],
            "depot": 0,
        }
    )
    out = {"routes": [[int(x) for x in r] for r in sol.routes], "cost": sol.cost, "time": sol.time}
    out["inner_wall"] = time.perf_counter() - t0
    (folder / "out.json").write_text(json.dumps(out))


def hgs_cvrp(prob, seconds: float, seed: int, slack: float = 0.3) -> PeerRun:
    """HGS-CVRP on ``prob`` (least total, capacity ``max_targets``) to about ``seconds`` of wall
    time; see the module docstring. ``slack``: the wall seconds expected beyond HGS's CPU limit
    (starting the child process, importing ``hygese``, reading its answer), taken off the limit."""
    run = PeerRun(HGS, "MINSUM", None, float(seconds))
    why = hgs_applicable(prob)
    if why:
        run.status, run.error = "not applicable", why
        return run
    if importlib.util.find_spec("hygese") is None:
        run.status, run.error = "unavailable", "hygese is not installed; pip install hygese (the bench extra)"
        return run
    t0 = time.perf_counter()
    folder = Path(tempfile.mkdtemp(prefix="hgs_"))
    try:
        nodes = np.concatenate([prob.robot_depots[:1], np.asarray(prob.targets, dtype=np.int64)])
        np.save(
            folder / "dist.npy", np.ascontiguousarray(prob.instance.dist[np.ix_(nodes, nodes)], np.float64)
        )
        cap = int(prob.bounds[1][0]) if prob.has_bounds else prob.n_targets
        limit = max(seconds - (time.perf_counter() - t0) - slack, 0.1 * seconds)
        job = {"limit": limit, "seed": int(seed), "capacity": cap, "m": prob.n_robots}
        (folder / "job.json").write_text(json.dumps(job))
        run.limit = limit
        cmd = [sys.executable, str(Path(__file__).resolve()), "--hgs-worker", str(folder)]
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=3 * seconds + 60)
        except subprocess.TimeoutExpired:
            run.wall = time.perf_counter() - t0
            run.error = f"HGS-CVRP did not stop within {3 * seconds + 60:g} s"
            return run
        run.wall = time.perf_counter() - t0
        if out.returncode != 0 or not (folder / "out.json").is_file():
            run.error = f"HGS-CVRP exit {out.returncode}; {(out.stderr or out.stdout)[-300:].strip()}"
            return run
        ans = json.loads((folder / "out.json").read_text())
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    run.routes, run.status = hgs_routes(ans["routes"], prob), "ok"
    run.info = {
        "capacity": cap,
        "cost": ans["cost"],
        "hgs_time": ans["time"],
        "inner_wall": ans["inner_wall"],
    }
    run.info["n_routes"] = len(ans["routes"])
    return rescore(run, prob)


# ------------------------------------------------------------------------------ PyVRP
def pyvrp_eps(prob, eps: float | None, seconds: float, seed: int) -> PeerRun:
    """PyVRP ILS: the least total with every route at most ``eps`` (``None``: no bound) in about
    ``seconds`` of wall time (model building included); see the module docstring."""
    run = PeerRun(PYVRP, "eps", None if eps is None else float(eps), float(seconds))
    t0 = time.perf_counter()
    try:
        import pyvrp
        from pyvrp import Model
        from pyvrp.stop import MaxRuntime
    except ImportError as e:
        run.status, run.error = "unavailable", f"pyvrp is not installed ({e}); pip install 'pyvrp>=0.14'"
        return run
    from sine_jax.problem.constraints import general_payload

    inst = prob.instance
    n = inst.n
    dist = inst.dist
    s = pyvrp_scale(dist)
    D = np.rint(dist * s).astype(np.int64)
    targets = [int(t) for t in prob.targets]
    is_t = np.zeros(n, dtype=bool)
    is_t[targets] = True
    deps = prob.robot_depots
    dep_nodes = sorted(set(deps.tolist()))
    bounded = prob.has_bounds
    cap = int(prob.bounds[1].max()) if bounded else None
    # payloads (demands that differ; whole numbers, as PyVRP's loads are): one load dimension
    payload = general_payload(prob)
    q = np.rint(prob.demand).astype(np.int64) if payload else None
    caps = prob.capacities
    forced = cap is not None and prob.n_targets > (prob.n_robots - 1) * cap  # every vehicle used
    if payload:  # … or the demands: the fleet less its smallest capacity cannot carry them
        forced = forced or float(prob.demand[targets].sum()) > float(caps.sum() - caps.min())
    optional = prob.required is not None  # optional clients: nothing forces a vehicle into use
    forced = forced and not optional
    bonus = 0 if forced else int(2 * D.max() + 10)
    dur = np.where(is_t[:, None] & is_t[None, :], bonus, 0).astype(np.int64)
    np.fill_diagonal(dur, 0)
    max_d = None if eps is None else math.floor(eps * s)
    model = Model()
    locs = [model.add_location(x=0, y=0) for _ in range(n)]
    depots = {d: model.add_depot(locs[d]) for d in dep_nodes}
    types: list[list[int]] = []  # the robots of each vehicle type, in the order added
    for d in dep_nodes:
        kw = {} if max_d is None else {"max_distance": max_d}
        groups = sorted({float(caps[k]) for k in range(prob.n_robots) if deps[k] == d}) if payload else [None]
        for c in groups:
            robots = [k for k in range(prob.n_robots) if deps[k] == d and (c is None or float(caps[k]) == c)]
            load = [int(c)] if payload and c is not None and np.isfinite(c) else [10**9] if payload else []
            model.add_vehicle_type(
                num_available=len(robots),
                capacity=load + ([cap] if bounded else []),
                start_depot=depots[d],
                end_depot=depots[d],
                unit_duration_cost=1 if bonus else 0,
                **kw,
            )
            types.append(robots)
    # optional targets: PyVRP's optional clients, rewards in its distance unit, each plus the
    # bonus (a visited client pays B on the edge it leaves by unless it ends a route: the bonus
    # back on every prize leaves B per used vehicle, so every vehicle is still used)
    for t in targets:
        extra = {"prize": round(prob.prize[t] * s) + bonus, "required": bool(prob.required_mask[t])}
        extra = extra if optional else {}
        load = ([int(q[t])] if payload else []) + ([1] if bounded else [])
        model.add_client(locs[t], delivery=load, **extra)
    data = model.data().replace(distance_matrices=[D], duration_matrices=[dur])
    limit = max(seconds - (time.perf_counter() - t0), 0.05)
    run.limit = limit
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = pyvrp.solve(data, stop=MaxRuntime(limit), seed=int(seed), display=False)
        except Exception as e:  # a peer's crash is a row
            run.wall = time.perf_counter() - t0
            run.error = f"{type(e).__name__}: {e}"
            return run
    for w in caught:  # shown, not silenced (research/peers.md); counted for the row
        warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    best = res.best
    routes = [np.zeros(0, dtype=np.int64) for _ in range(prob.n_robots)]
    client_loc = [c.location for c in data.clients()]
    for r in best.routes():
        visits = [client_loc[a.idx] for a in r if a.is_client()]
        routes[types[r.vehicle_type()].pop(0)] = np.asarray(visits, dtype=np.int64)
    run.wall = time.perf_counter() - t0
    run.routes = routes
    run.info = {
        "scale": s,
        "bonus": bonus,
        "pyvrp_feasible": bool(best.is_feasible()),
        "iterations": int(res.num_iterations),
        "penalty_bound_warnings": sum(w.category.__name__ == "PenaltyBoundWarning" for w in caught),
        "excess_distance": int(best.excess_distance()),
        "excess_load": [int(x) for x in best.excess_load()],
    }
    if best.is_feasible():
        run.status = "ok"
    else:
        run.status = "infeasible"
        run.error = (
            f"PyVRP found no feasible solution in {seconds:g} s (excess distance "
            f"{best.excess_distance()}, excess load {list(best.excess_load())})"
        )
    longest = max((len(r) + 1 for r in routes), default=1)
    return rescore(run, prob, eps, tol=0.5 * longest / s)


def _self_test() -> int:  # pragma: no cover - a manual check: python benchmarks/_live_peers.py eil51 3
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import sine_jax as sj

    name, m = sys.argv[1], int(sys.argv[2])
    prob = sj.Problem(sj.load_tsplib(name), m, depots=0)
    for obj in ("MINMAX", "MINSUM"):
        r = lkh3_mtsp(prob, obj, 5.0, 0, lkh3_binary())
        print(obj, r.status, r.total, r.max, f"{r.wall:.2f} s", r.error)
    r = pyvrp_eps(prob, None, 5.0, 0)
    print("PyVRP", r.status, r.total, r.max, f"{r.wall:.2f} s", r.error)
    cap = sj.Problem(prob.instance, m, depots=0, min_targets=1, max_targets=-(-prob.n_targets // m))
    r = hgs_cvrp(cap, 5.0, 0)
    print("HGS-CVRP", r.status, r.total, r.max, f"{r.wall:.2f} s", r.error)
    return 0


if __name__ == "__main__":  # pragma: no cover
    if sys.argv[1:2] == ["--hgs-worker"]:
        _hgs_worker(Path(sys.argv[2]))
        sys.exit(0)
    sys.exit(_self_test())
