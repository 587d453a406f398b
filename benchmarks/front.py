"""The total-vs-max trade-off front of ``sj.front`` against a live peer front built in the same
total wall time, on the same machine, in one run; every solution re-scored by ``sj.evaluate``
in float64.

    python benchmarks/front.py run   [--time 60] [--points 8] [--seeds 0,1,2] [--cells dev|held-out|NAME,..]
                                     [--lkh PATH] [--store benchmarks/front.jsonl.gz]
    python benchmarks/front.py ends  [--cells NAME,..] [--store ..]   # the ends vs single solves
    python benchmarks/front.py table [--time 60] [--points 8] [--store ..]
                                     [--figure front_CELL.png --figure-cell CELL [--figure-seed 0]]

Protocol, per (cell, seed), for ``T`` seconds and ``K`` points:

1. **The peer front: K runs sharing T seconds of measured wall time.** Run ``i`` (0-based, in
   order) gets ``b_i = (T − W_i) / (K − i)`` wall seconds, ``W_i`` the measured wall time of the
   runs before it, so any run's overshoot (LKH-3 counts CPU seconds and reads its matrix first)
   comes out of the later runs and the K runs together take T (a run that finishes early hands
   its rest on). The runs (:mod:`benchmarks._live_peers`):

   - shared depot and an LKH-3 binary: run 0 LKH-3 ``MTSP_OBJECTIVE = MINMAX``, run 1 LKH-3
     ``MINSUM`` (``MTSP_MIN_SIZE`` / ``MTSP_MAX_SIZE`` on bounded cells); then K − 2 PyVRP ILS
     ε-constraint runs (least total, every route at most ε) on
     ``ε_j = lo + (hi − lo)·j / (K − 1)``, ``j = 1 … K − 2``, ``lo`` = LKH-3's min-max value and
     ``hi`` = the longest route of LKH-3's min-sum solution (evenly spaced, ends excluded: the
     ends are LKH-3's). LKH-3's second run is given ``b_1`` less the first run's wall overshoot
     over its CPU limit, so both take about their share.
   - per-robot depots (LKH-3's mTSP has one depot: its two rows say "not applicable", with no
     time), or no LKH-3 binary (rows "unavailable"): PyVRP ILS alone. Run 0: least total, no ε
     (``hi`` = its longest route, ``S`` its total). Runs 1 … ⌈(K − 1)/2⌉: bisection for the
     min-max end, ``ε = (a + b)/2`` with ``b`` the least max any feasible run reached so far
     (first ``hi``) and ``a`` the largest ε found infeasible so far (first the lower bound
     ``max(S/m, max_t min_k 2·d(depot_k, t))``): a feasible answer lowers ``b`` to its max, an
     infeasible one raises ``a`` to ε. The remaining runs spread evenly strictly between ``b``
     (then ``lo``) and ``hi`` as above.
   - if an end is missing (an LKH-3 run failed), its slot's successor falls back to the PyVRP
     rule for that end (least total for ``hi``, bisection for ``lo``).

   Unavailable and not-applicable rows take no slot and no time; failed and infeasible runs
   keep their slot and their time. The peer front is the non-dominated set of the feasible runs.
2. **Ours:** ``sj.front(prob, time_limit=W, points=K, method="auto", seeds=(seed,))`` with
   ``W`` the peer front's measured wall time (``W ≈ T``); its own wall time is measured too.
   With ``--warmup`` (the default) an untimed 1-second ``sj.front`` of the same cell runs
   before its first timed seed, so that the timed run loads its programs from the compile caches instead of
   compiling them (as a planner that has run once before does; the peers are compiled
   binaries); ``--no-warmup`` times a cold start, compilation included.
3. **Scores:** both fronts re-scored by ``sj.evaluate``; a common reference point
   ``reference_point(ours, peer, factor=1.1)``; ``hypervolume`` of each and the ratio
   ours / peer (> 1: ours dominates more); Zitzler's ε-indicators both ways,
   ``I_ε+(ours, peer)``, ``I_ε+(peer, ours)``, ``I_ε×(ours, peer)``, ``I_ε×(peer, ours)``
   (``I(A, B) <= 0`` / ``<= 1``: A weakly dominates all of B); the wall times, the number of
   points, and whether any reported point of ours is dominated by another reported point of
   ours (on the reported and on the re-scored values).

Cells (:data:`CELLS`): n 100 … 1002, m 3 … 10, shared depot (TSPLIB node 1) and per-robot depots
(the first m nodes, as benchmarks/peers.py), without and with size bounds (``1 … ⌈1.25·targets
/ m⌉`` targets per robot: the bound binds the min-sum end without collapsing the front), one
lat/lon cell (``geographic-400``, haversine metres). **Split rule:** a cell is *dev* when its
instance appears in another benchmark, experiment, test or document of this repository (its
behaviour has been looked at while tuning); *held-out* when it appears nowhere else (checked by
grep when the table was written, 2026-12-22). A benchmark that starts using a held-out instance
moves its cell to dev; headline numbers are quoted for held-out cells.

Store: gzip-compressed JSONL (one gzip member per row, appended as each run finishes, so an
interrupted panel keeps what it finished). Rows: ``peer_run`` (every peer run, routes included,
with status ok / infeasible / failed / unavailable / not applicable), ``ours`` (sj.front's
points, routes included) and ``summary`` (the scores above). A rerun skips each (cell, seed, T,
K, peer) that has a summary (``--again``: a summary from this commit), so a panel can run in
parts; the table takes each (cell, seed)'s latest summary; a (cell, seed) cut off before its
summary is run again whole (its earlier rows stay, with another ``attempt``).
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import sys
import time
import uuid
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._common import commit, machine  # noqa: E402
from benchmarks._live_peers import (  # noqa: E402
    LKH3,
    PYVRP,
    PeerRun,
    lkh3_applicable,
    lkh3_binary,
    lkh3_mtsp,
    pyvrp_eps,
)

#: (name, instance, m, depots, bounds, split): depots "s" = one shared depot (node 0), "p" = per
#: robot (nodes 0 … m−1); bounds "-" = none (1 … targets), "b" = 1 … ⌈1.25·targets/m⌉.
CELLS = [
    ("kroA100-3s", "kroA100", 3, "s", "-", "dev"),
    ("lin318-5s-b", "lin318", 5, "s", "b", "dev"),
    ("pcb442-4p", "pcb442", 4, "p", "-", "dev"),
    ("rat783-8p-b", "rat783", 8, "p", "b", "dev"),
    ("pr1002-10s", "pr1002", 10, "s", "-", "dev"),
    ("kroB150-3s-b", "kroB150", 3, "s", "b", "held-out"),
    ("gil262-6s", "gil262", 6, "s", "-", "held-out"),
    ("a280-5p", "a280", 5, "p", "-", "held-out"),
    ("d493-8s-b", "d493", 8, "s", "b", "held-out"),
    ("pa561-6p-b", "pa561", 6, "p", "b", "held-out"),
    ("dsj1000-10s", "dsj1000", 10, "s", "-", "held-out"),
    ("geographic-400-4s", "geographic-400", 4, "s", "-", "held-out"),
]
BOUND_SLACK = 1.25
PEER_LKH = f"{LKH3} + {PYVRP}"
DEFAULT_STORE = ROOT / "benchmarks" / "front.jsonl.gz"


def cell_problem(instance: str, m: int, depots: str, bounds: str):
    """The cell's :class:`sine_jax.Problem` (see :data:`CELLS`)."""
    import sine_jax as sj

    inst = sj.resolve_instance(instance)
    dep = 0 if depots == "s" else list(range(m))
    n_t = inst.n - (1 if depots == "s" else m)
    kw = {} if bounds == "-" else {"min_targets": 1, "max_targets": math.ceil(BOUND_SLACK * n_t / m)}
    return sj.Problem(inst, m, dep, **kw)


def select_cells(spec: str | None) -> list[tuple]:
    if not spec:
        return list(CELLS)
    want = spec.split(",")
    names = {c[0] for c in CELLS}
    bad = [w for w in want if w not in names and w not in ("dev", "held-out")]
    if bad:
        raise SystemExit(f"--cells: unknown {bad}; cells: {sorted(names)}, or dev / held-out")
    return [c for c in CELLS if c[0] in want or c[5] in want]


# ------------------------------------------------------------------------------ store
def load(store: Path) -> list[dict]:
    """Every row of the store (a torn last member of an interrupted append is dropped)."""
    rows: list[dict] = []
    if not store.is_file():
        return rows
    try:
        with gzip.open(store, "rt") as f:
            for line in f:
                try:
                    rows.append(json.loads(line))
                except ValueError:
                    continue
    except (EOFError, OSError, zlib.error):  # a torn gzip member at the end
        pass
    return rows


def append(store: Path, row: dict) -> None:
    store.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(store, "at") as f:
        f.write(json.dumps(row) + "\n")


# ------------------------------------------------------------------------------ peer front
def _round_trip_bound(prob) -> float:
    """``max_t min_k 2·d(depot_k, t)``: a lower bound on any solution's longest route."""
    d = prob.instance.dist
    deps = np.asarray(sorted(set(prob.robot_depots.tolist())))
    t = np.asarray(prob.targets)
    return float((d[np.ix_(deps, t)] + d[np.ix_(t, deps)].T).min(axis=0).max())


def peer_front(prob, T: float, K: int, seed: int, binary: str | None, emit) -> tuple[list[PeerRun], str]:
    """The K peer runs of the module docstring's rule, each passed to ``emit`` as it ends."""
    runs: list[PeerRun] = []
    spent, slot = 0.0, 0

    def budget() -> float:
        return max((T - spent) / max(K - slot, 1), 0.05)

    def done(r: PeerRun, takes_slot: bool = True) -> PeerRun:
        nonlocal spent, slot
        runs.append(r)
        if takes_slot:
            spent += r.wall
            slot += 1
        emit(r, slot - 1 if takes_slot else None)
        return r

    lo = hi = total_s = None
    why = lkh3_applicable(prob)
    use_lkh = not why and binary is not None
    if use_lkh:
        r = done(lkh3_mtsp(prob, "MINMAX", budget(), seed, binary))
        if r.status == "ok":
            lo = r.max
        slack = max(0.05, r.wall - (r.limit or r.wall))
        r = done(lkh3_mtsp(prob, "MINSUM", budget(), seed, binary, slack=slack))
        if r.status == "ok":
            hi, total_s = r.max, r.total
    else:
        for obj in ("MINMAX", "MINSUM"):
            done(lkh3_mtsp(prob, obj, 0.0, seed, binary), takes_slot=False)
    if hi is None and slot < K:
        r = done(pyvrp_eps(prob, None, budget(), seed))
        if r.status == "ok":
            hi, total_s = r.max, r.total
    if hi is None:  # no least-total end: the ε values cannot be placed
        return runs, PEER_LKH if use_lkh else PYVRP
    if lo is None:
        a = max(total_s / prob.n_robots, _round_trip_bound(prob))
        b = hi
        for _ in range(math.ceil((K - slot) / 2)):
            eps = 0.5 * (a + b)
            r = done(pyvrp_eps(prob, eps, budget(), seed))
            if r.status == "ok":
                b = min(b, r.max)
            else:
                a = eps
        lo = b
    hi = max(hi, lo)
    rest = K - slot
    for j in range(1, rest + 1):
        done(pyvrp_eps(prob, lo + (hi - lo) * j / (rest + 1), budget(), seed))
    return runs, PEER_LKH if use_lkh else PYVRP


# ------------------------------------------------------------------------------ scores
def dominated_count(xy: np.ndarray) -> int:
    """How many points another point dominates (``<=`` in both, ``<`` in one)."""
    n = 0
    for i in range(len(xy)):
        le = (xy[:, 0] <= xy[i, 0]) & (xy[:, 1] <= xy[i, 1])
        lt = (xy[:, 0] < xy[i, 0]) | (xy[:, 1] < xy[i, 1])
        n += bool(np.any(le & lt))
    return n


def scores(ours: np.ndarray, peer: np.ndarray) -> dict:
    """Hypervolumes with a common reference point and the ε-indicators both ways."""
    from sine_jax.front.model import (
        epsilon_additive,
        epsilon_multiplicative,
        hypervolume,
        reference_point,
    )

    out: dict = {}
    parts = [x for x in (ours, peer) if len(x)]
    if not parts:
        return out
    ref = reference_point(*parts, factor=1.1)
    out["ref"] = list(ref)
    out["hv_ours"] = hypervolume(ours, ref) if len(ours) else 0.0
    out["hv_peer"] = hypervolume(peer, ref) if len(peer) else 0.0
    # no ratio without both fronts (a failed side is shown as such, not as a ratio of 0 or ∞)
    out["hv_ratio"] = out["hv_ours"] / out["hv_peer"] if out["hv_peer"] > 0 and len(ours) else None
    if len(ours) and len(peer):
        out["eps_add_ours_peer"] = epsilon_additive(ours, peer)
        out["eps_add_peer_ours"] = epsilon_additive(peer, ours)
        out["eps_mul_ours_peer"] = epsilon_multiplicative(ours, peer)
        out["eps_mul_peer_ours"] = epsilon_multiplicative(peer, ours)
    return out


def _xy(points) -> np.ndarray:
    return np.asarray([(p["total"], p["max"]) for p in points], dtype=np.float64).reshape(-1, 2)


# ------------------------------------------------------------------------------ panel
def run_cell(cell: tuple, seed: int, args, binary: str | None, store: Path, stamp: dict) -> None:
    import sine_jax as sj
    from sine_jax.front import non_dominated

    name, instance, m, depots, bounds, split = cell
    prob = cell_problem(instance, m, depots, bounds)
    T, K = float(args.time), int(args.points)
    attempt = uuid.uuid4().hex[:12]
    base = dict(
        cell=name,
        instance=instance,
        n=prob.instance.n,
        m=m,
        depots=depots,
        bounds=bounds,
        split=split,
        seed=seed,
        time=T,
        points=K,
        attempt=attempt,
        **stamp,
    )

    def emit(r: PeerRun, slot) -> None:
        append(store, {"kind": "peer_run", **base, "slot": slot, **r.record()})
        what = f"{r.solver} {r.objective}" + (f" ε={r.eps:.6g}" if r.eps is not None else "")
        val = f"total {r.total:.2f} max {r.max:.2f}" if r.total is not None else r.error[:70]
        print(
            f"  {name} seed {seed} [{slot if slot is not None else '-'}] {what:34s} {r.status:14s} "
            f"{val}  {r.wall:.2f} s / {r.budget:.2f}",
            flush=True,
        )

    runs, peer_kind = peer_front(prob, T, K, seed, binary, emit)
    peer_wall = float(sum(r.wall for r in runs))
    ok = [r for r in runs if r.status == "ok"]
    peer_pts = non_dominated(ok)
    peer = [
        {"total": r.total, "max": r.max, "solver": r.solver, "objective": r.objective, "eps": r.eps}
        for r in peer_pts
    ]

    row = {"kind": "ours", **base, "time_limit": peer_wall, "status": "ok", "error": ""}
    if args.warmup and seed == args.warm_seed:  # fill this cell's compile caches (untimed, unscored)
        tw = time.perf_counter()
        sj.front(prob, time_limit=1.0, points=K, method="auto", seeds=(seed,), progress=False)
        row["warmup_wall"] = time.perf_counter() - tw
    t0 = time.perf_counter()
    try:
        fr = sj.front(prob, time_limit=peer_wall, points=K, method="auto", seeds=(seed,), progress=False)
        wall = time.perf_counter() - t0
    except Exception as e:  # our failure is a row too
        wall, fr = time.perf_counter() - t0, None
        row.update(status="failed", error=f"{type(e).__name__}: {e}")
    pts = []
    for p in fr.points if fr is not None else ():
        rec = {
            "reported_total": float(p.total),
            "reported_max": float(p.max),
            "lam": p.lam,
            "eps": p.eps,
            "seed": p.seed,
            "source": p.source,
            "routes": [[int(x) for x in r] for r in p.routes],
        }
        try:
            ev = sj.evaluate(prob, list(p.routes))
            rec.update(total=float(ev.total), max=float(ev.max), feasible=True)
        except ValueError as e:
            rec.update(total=None, max=None, feasible=False, error=str(e))
        pts.append(rec)
    reported = np.asarray([(p["reported_total"], p["reported_max"]) for p in pts]).reshape(-1, 2)
    feas = [p for p in pts if p["feasible"]]
    ours_xy = _xy(feas)
    dev = max(
        (abs(p[k] - p[f"reported_{k}"]) / max(p[k], 1e-12) for p in feas for k in ("total", "max")),
        default=0.0,
    )
    if row["status"] == "ok" and not feas:
        row.update(status="no feasible point", error=f"{len(pts)} points, none passes sj.evaluate")
    row.update(wall=wall, points_found=pts, meta=dict(fr.meta) if fr is not None else {})
    append(store, json.loads(json.dumps(row, default=str)))

    summary = {
        "kind": "summary",
        **base,
        "peer": peer_kind,
        "status": row["status"],
        "wall_peer": peer_wall,
        "wall_ours": wall,
        "time_limit_ours": peer_wall,
        "n_points_ours": len(ours_xy),
        "n_points_peer": len(peer),
        "infeasible_ours": len(pts) - len(feas),
        "peer_runs": {s: sum(r.status == s for r in runs) for s in {r.status for r in runs}},
        "dominated_ours_reported": dominated_count(reported),
        "dominated_ours_rescored": dominated_count(ours_xy),
        "rescore_rel_dev": dev,
        "front_ours": ours_xy.tolist(),
        "front_peer": peer,
    }
    summary.update(scores(ours_xy, _xy(peer)))
    append(store, summary)
    hv, em = (
        summary.get("hv_ratio"),
        (summary.get(k, math.nan) for k in ("eps_mul_ours_peer", "eps_mul_peer_ours")),
    )
    print(
        f"  {name} seed {seed}: peer [{peer_kind}] {len(peer)} points in {peer_wall:.1f} s; ours "
        f"{len(ours_xy)} points in {wall:.1f} s (limit {peer_wall:.1f}); HV ours/peer {_fmt(hv)}; "
        "I_ε× ours→peer {:.4f}, peer→ours {:.4f}; ".format(*em)
        + f"dominated ours {summary['dominated_ours_reported']}/{summary['dominated_ours_rescored']} "
        "(reported/re-scored)",
        flush=True,
    )
    print(f"    peer front (total, max): {[(round(p['total'], 2), round(p['max'], 2)) for p in peer]}")
    print(
        f"    our front  (total, max): {[(round(t, 2), round(v, 2)) for t, v in ours_xy.tolist()]}",
        flush=True,
    )


def panel(args) -> int:
    store = Path(args.store or DEFAULT_STORE)
    binary = lkh3_binary(args.lkh)
    seeds = [int(s) for s in args.seeds.split(",")]
    cells = select_cells(args.cells)
    stamp = {"commit": commit(), "machine": machine(), "lkh3": binary}
    done = {
        (r["cell"], r["seed"], r["time"], r["points"], r["peer"])
        for r in load(store)
        if r.get("kind") == "summary" and (not args.again or r.get("commit") == stamp["commit"])
    }
    print(
        f"# front: T = {args.time:g} s, K = {args.points}, seeds {seeds}, {len(cells)} cells; LKH-3 "
        f"{binary or 'unavailable'}; {stamp['machine']}; commit {stamp['commit']}; store {store}",
        flush=True,
    )
    for cell in cells:
        prob = cell_problem(*cell[1:5])
        kind = PEER_LKH if binary and not lkh3_applicable(prob) else PYVRP
        todo = [s for s in seeds if (cell[0], s, float(args.time), int(args.points), kind) not in done]
        args.warm_seed = todo[0] if todo else None  # one warm-up per cell: its seeds share the shapes
        for seed in todo:
            run_cell(cell, seed, args, binary, store, stamp)
    return table(args, store)


# ------------------------------------------------------------------------------ ends
def ends(args) -> int:
    """Both ends of each stored front against single sine+ solves given the same per-point
    time: ``sj.solve(λ = 0)`` and ``sj.solve(λ = 1)`` with ``time_limit = W / K`` (``W`` the
    front's time limit), the same seed, re-scored by ``sj.evaluate``. Rows of kind ``ends``
    in the same store, for each (cell, seed, T, K)'s latest summary (a rerun skips what is
    stored); the table gives our front's least max /
    the λ = 0 solve's max and our least total / the λ = 1 solve's total (target ≤ 1.005)."""
    import sine_jax as sj

    store = Path(args.store or DEFAULT_STORE)
    rows = load(store)
    latest = {  # each (cell, seed, T, K)'s latest summary, as the table reads them
        (r["cell"], r["seed"], r["time"], r["points"]): r for r in rows if r.get("kind") == "summary"
    }
    attempts = {r["attempt"] for r in latest.values()}
    have = {r["attempt"] for r in rows if r.get("kind") == "ends"}  # runs whose ends are measured
    by_name = {c[0]: c for c in CELLS}
    wanted = set(args.cells.split(",")) if args.cells else None
    for r in latest.values():
        if r["status"] != "ok" or r["attempt"] in have or r["cell"] not in by_name:
            continue
        if wanted is not None and r["cell"] not in wanted:
            continue
        prob = cell_problem(*by_name[r["cell"]][1:5])
        per_point = float(r["time_limit_ours"]) / int(r["points"])
        out = {"kind": "ends", **{k: r[k] for k in ("cell", "seed", "time", "points", "split", "attempt")}}
        out.update(per_point=per_point, commit=commit(), machine=machine())
        for lam, what in ((0.0, "max"), (1.0, "total")):
            res = sj.solve(prob, "sine+", seed=int(r["seed"]), lam=lam, time_limit=per_point)
            ev = sj.evaluate(prob, res.routes)
            front = np.asarray(r["front_ours"], dtype=np.float64).reshape(-1, 2)
            ours = float(front[:, 1 if what == "max" else 0].min())
            single = float(ev.max if what == "max" else ev.total)
            out[f"single_{what}"], out[f"front_{what}"], out[f"ratio_{what}"] = single, ours, ours / single
            out[f"single_{what}_routes"] = [[int(x) for x in q] for q in res.routes]
        append(store, out)
        rows.append(out)
        print(
            f"  {r['cell']} seed {r['seed']}: per point {per_point:.2f} s; least max front/single "
            f"{out['ratio_max']:.4f}; least total front/single {out['ratio_total']:.4f}",
            flush=True,
        )
    ends_table(rows, attempts)
    return 0


def ends_table(rows: list[dict], attempts: set) -> None:
    """The ``ends`` rows of the given summaries' attempts, a line per cell (worst seed)."""
    done = [r for r in rows if r.get("kind") == "ends" and r.get("attempt") in attempts]
    if not done:
        return
    order = {c[0]: i for i, c in enumerate(CELLS)}
    print(
        "\n| cell | split | seeds | per point s | least max: front / λ=0 solve | "
        "least total: front / λ=1 solve |"
    )
    print("|---|---|---|---|---|---|")
    for cell in sorted({r["cell"] for r in done}, key=lambda c: order.get(c, 99)):
        rs = [r for r in done if r["cell"] == cell]
        worst = (max(r["ratio_max"] for r in rs), max(r["ratio_total"] for r in rs))
        pp = np.mean([r["per_point"] for r in rs])
        print(
            f"| {cell} | {rs[0]['split']} | {len(rs)} | {pp:.2f} | {worst[0]:.4f} (worst) | "
            f"{worst[1]:.4f} (worst) |"
        )
    ratios = [max(r["ratio_max"], r["ratio_total"]) for r in done]
    print(
        f"\nends: worst of both ends front/single {max(ratios):.4f} over {len(done)} (cell, seed) runs "
        "(target ≤ 1.005)"
    )


# ------------------------------------------------------------------------------ table
def _fmt(x, f="{:.4f}") -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)


def table(args, store: Path | None = None) -> int:
    store = store or Path(args.store or DEFAULT_STORE)
    every = load(store)
    rows = [r for r in every if r.get("kind") == "summary"]
    if args.time is not None:
        rows = [r for r in rows if r["time"] == float(args.time)]
    if args.points is not None:
        rows = [r for r in rows if r["points"] == int(args.points)]
    best: dict = {}  # one summary per (cell, seed, T, K): the LKH-3 peer where there is one, the latest
    for r in rows:
        k = (r["cell"], r["seed"], r["time"], r["points"])
        if k not in best or (r["peer"] == PEER_LKH) >= (best[k]["peer"] == PEER_LKH):
            best[k] = r
    by: dict = {}
    for r in best.values():
        by.setdefault((r["cell"], r["time"], r["points"]), []).append(r)
    order = {c[0]: i for i, c in enumerate(CELLS)}
    print(
        "| cell | split | n | m | depots | bounds | T s | K | peer | seeds | HV ours/peer | min | "
        "I_ε×(ours,peer) | I_ε×(peer,ours) | points ours / peer | wall peer / ours s | dominated |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    cell_means: dict = {}
    for (cell, T, K), rs in sorted(by.items(), key=lambda kv: (kv[0][1], kv[0][2], order.get(kv[0][0], 99))):
        rs = sorted(rs, key=lambda r: r["seed"])
        ratios = [r["hv_ratio"] for r in rs if r.get("hv_ratio") is not None]
        mean = float(np.mean(ratios)) if ratios else None
        if mean is not None:
            cell_means[(cell, T, K)] = (mean, rs[0]["split"])
        em1 = [r["eps_mul_ours_peer"] for r in rs if "eps_mul_ours_peer" in r]
        em2 = [r["eps_mul_peer_ours"] for r in rs if "eps_mul_peer_ours" in r]
        dom = sum(r["dominated_ours_reported"] > 0 or r["dominated_ours_rescored"] > 0 for r in rs)
        fails = sum(r["status"] != "ok" for r in rs)
        r0 = rs[0]
        cols = [
            cell,
            r0["split"],
            r0["n"],
            r0["m"],
            "shared" if r0["depots"] == "s" else "per-robot",
            "1…⌈1.25t/m⌉" if r0["bounds"] == "b" else "none",
            f"{T:g}",
            K,
            " / ".join(sorted({r["peer"] for r in rs})),
            f"{len(rs)}" + (f" ({fails} failed)" if fails else ""),
            _fmt(mean),
            _fmt(min(ratios) if ratios else None),
            _fmt(np.mean(em1) if em1 else None),
            _fmt(np.mean(em2) if em2 else None),
            "{:.1f} / {:.1f}".format(
                *(np.mean([r[k] for r in rs]) for k in ("n_points_ours", "n_points_peer"))
            ),
            "{:.1f} / {:.1f}".format(*(np.mean([r[k] for r in rs]) for k in ("wall_peer", "wall_ours"))),
            "none" if dom == 0 else f"{dom} of {len(rs)} seeds",
        ]
        print("| " + " | ".join(str(c) for c in cols) + " |")
    if cell_means:
        print()
        for label, sel in (("all", None), ("dev", "dev"), ("held-out", "held-out")):
            vals = [(v, c) for c, (v, s) in cell_means.items() if sel is None or s == sel]
            if not vals:
                continue
            g = float(np.exp(np.mean([math.log(v) for v, _ in vals])))
            worst = min(vals)
            print(
                f"{label}: geometric mean HV ours/peer {g:.4f} over {len(vals)} cells; worst "
                f"{worst[1][0]} {worst[0]:.4f}"
            )
        dom_total = sum(
            r["dominated_ours_reported"] > 0 or r["dominated_ours_rescored"] > 0 for r in best.values()
        )
        print(f"dominated points in our reported fronts: {dom_total} of {len(best)} (cell, seed) runs")
        ends_table(every, {r["attempt"] for r in best.values()})
    if args.figure:
        figure(args, list(best.values()))
    return 0


def figure(args, rows: list[dict]) -> None:
    cell = args.figure_cell or (rows[0]["cell"] if rows else None)
    pick = [
        r for r in rows if r["cell"] == cell and (args.figure_seed is None or r["seed"] == args.figure_seed)
    ]
    if not pick:
        print(f"figure: no summary for cell {cell!r} (seed {args.figure_seed})")
        return
    r = sorted(pick, key=lambda r: r["seed"])[0]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for xy, label, style in (
        (np.asarray(r["front_ours"]).reshape(-1, 2), f"sj.front ({r['wall_ours']:.0f} s)", "o-"),
        (_xy(r["front_peer"]), f"{r['peer']} ({r['wall_peer']:.0f} s)", "s--"),
    ):
        if len(xy):
            xy = xy[np.argsort(xy[:, 0])]
            ax.step(xy[:, 0], xy[:, 1], style, where="post", label=label, ms=4)
    ax.set_xlabel("total Σ L_k")
    ax.set_ylabel("max L_k")
    ax.set_title(f"{r['cell']} seed {r['seed']}: HV ours/peer {_fmt(r.get('hv_ratio'))}", fontsize=9)
    ax.legend(fontsize=8)
    fig.savefig(args.figure, dpi=110, bbox_inches="tight")
    print(f"wrote {args.figure}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=["run", "table", "ends"])
    ap.add_argument("--time", type=float, default=None, help="T: wall seconds per front (run: 60)")
    ap.add_argument("--points", type=int, default=None, help="K: runs / points per front (run: 8)")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--cells", default=None, help="cell names, or dev / held-out (default: all)")
    ap.add_argument("--lkh", default=None, help="the LKH-3 binary (default $LKH3_BIN)")
    ap.add_argument(
        "--store", default=None, help=f"gzip JSONL store (default {DEFAULT_STORE.relative_to(ROOT)})"
    )
    ap.add_argument(
        "--warmup",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="run: an untimed 1-s sj.front first, so the timed one finds its programs compiled",
    )
    ap.add_argument(
        "--again",
        action="store_true",
        help="run: rerun (peers and ours) every (cell, seed) without a summary from this commit",
    )
    ap.add_argument("--figure", default=None, help="table: draw one cell's two fronts (PNG)")
    ap.add_argument("--figure-cell", default=None)
    ap.add_argument("--figure-seed", type=int, default=None)
    args = ap.parse_args(argv)
    if args.command == "table":
        return table(args)
    if args.command == "ends":
        return ends(args)
    args.time = 60.0 if args.time is None else args.time
    args.points = 8 if args.points is None else args.points
    if args.points < 2 or not args.time > 0:
        raise SystemExit("--points must be >= 2 and --time > 0")
    return panel(args)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # the store keeps every finished row; a rerun resumes
        print("front: stopped; the rows already stored are kept", file=sys.stderr)
        sys.exit(130)
