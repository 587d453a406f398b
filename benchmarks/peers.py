"""sine+ against live peers — LKH-3, HGS-CVRP and PyVRP ILS — on the same problem, in the same
measured wall time, on the same machine, one run after the other; every solution re-scored by
``sj.evaluate`` in float64 and stored with its routes.

    python benchmarks/peers.py cells [--panel held-out|dev|all]               # the panels, by the rule
    python benchmarks/peers.py run   [--panel held-out] [--cells NAME,..] [--seeds 0,1,2]
                                     [--peers lkh3,hgs,pyvrp] [--time T] [--lkh PATH]
                                     [--store benchmarks/peers.jsonl.gz] [--dry-run] [--no-warmup]
    python benchmarks/peers.py table [--panel held-out|dev|all] [--time T] [--store ..]
    python benchmarks/peers.py published --part minsum|minmax [--time T] [--figure F.png]

Protocol, per (cell, seed, peer), in this order:

1. **The peer runs first**, to the cell's budget ``T`` (:func:`budget`: 60 s up to 1 000 targets,
   300 s above; ``--time`` overrides it, for smoke runs), through :mod:`benchmarks._live_peers`:
   **LKH-3** 3.0.8's mTSP (``--lkh``, ``$LKH3_BIN`` or where ``benchmarks/build_lkh3.sh`` builds
   it, :data:`LKH3_BUILT`),
   ``MTSP_OBJECTIVE = MINMAX`` on min-max cells (``MINSUM`` with the size bounds as
   ``MTSP_MIN_SIZE`` / ``MTSP_MAX_SIZE`` on min-sum cells when ``--peers`` names ``lkh3``);
   **HGS-CVRP** (``hygese``; float distances, depot index 0, capacity = ``max_targets``, unit
   demands) and **PyVRP ILS** (``pyvrp_eps`` with no ε: least total, capacity = ``max_targets``,
   distances scaled so the longest edge is 1e4, its warnings visible) on min-sum cells. LKH-3 and
   HGS-CVRP count CPU seconds, so their process wall time is measured.
2. **sine+ then gets the peer's measured wall time**: ``sj.solve(prob, "sine+", lam=λ,
   time_limit=W, seed=seed)`` with defaults (λ = 0 on min-max cells, 1 on min-sum cells); ``W``
   is the peer's wall time when it returned routes (feasible or not), ``T`` when it failed
   without any. With ``--warmup`` (the default) an untimed 1-s solve of the same cell runs before
   its first timed solve in the process (compiled programs from the caches, as a planner that ran
   once before has them; the peers are compiled binaries).
3. **Scores**: both answers re-scored by ``sj.evaluate`` (partition, depots, size bounds); the
   ratio sine+ / peer of the cell's objective (the longest route on min-max cells, the total on
   min-sum cells), per seed where both are feasible; a cell's ratio is the geometric mean over its
   seeds, a panel's the geometric mean over its cells, beside its worst cell and the number of
   failed or infeasible rows of either side (shown, never dropped).

Peers that cannot express a cell (HGS-CVRP and LKH-3 with per-robot depots) give a "not
applicable" row and no sine+ run; a peer not installed here gives an "unavailable" row, tried
again by the next run.

Panels (fixed by this rule, 2026-12-25):

- **development** (``dev``): the cells the defaults were tuned on and may be tuned on —
  :data:`MINSUM_CELLS` (min-sum with depots, 1 … ⌈targets/m⌉ targets per robot, shared depot
  node 0 or per-robot depots) and the :data:`LKH3_MINMAX` cells (min-max, depot node 0, no
  bounds; LKH-3's published values shown beside the live run).
- **held-out**: every TSPLIB instance (``TYPE : TSP``) in ``$SINE_JAX_DATA`` with 200 … 6 000
  targets (``DIMENSION − 1``, node 0 the depot) that is not named anywhere in this repository
  (:data:`EXCLUDED`: the instances of benchmarks/, experiments/, tests/, docs/, notebooks/ and
  sine_jax/ — the front panel, the paper's instances, sine+'s docstrings — and variants of those),
  sorted by (size, name) and cut into consecutive groups of :data:`HELD_OUT_STRIDE`, the middle
  one of each group (:func:`held_out_rule`; its answer on the data of 2026-12-25 is
  :data:`HELD_OUT_INSTANCES`). Each gives min-max cells (depot node 0, no bounds, m ∈
  :data:`MINMAX_M`; peer LKH-3 MINMAX) and min-sum cells (depot node 0, capacity ⌈(n−1)/m⌉ with
  unit demands and at least one target per robot, m ∈ :data:`MINSUM_M`; peers HGS-CVRP and PyVRP
  ILS); seeds 0–2. An instance that a benchmark, experiment or tuning starts using leaves the
  held-out panel only by changing this rule, in the open (tests/test_peers_harness.py fails when
  a tracked file other than the panel's own names a held-out instance).

Store: gzip-compressed JSONL (``benchmarks/peers.jsonl.gz``; one gzip member per row, appended as
each run ends, so an interrupted panel keeps what it finished). Rows: ``peer`` (the peer run,
:meth:`PeerRun.record`: status, wall, routes, re-scored total and max) and ``ours`` (the sine+ run
paired with it: the time limit it was given, its wall time, status, routes, re-scored total and
max); both carry the commit, the machine, the LKH-3 binary and the 1-minute load average as the
pair started. A rerun skips each (cell, seed, T, peer) with an ``ours`` row (or a "not applicable" peer
row); a peer row without its ``ours`` row (cut off between the two) is kept and only sine+ runs,
with that peer's wall time. The stores of the earlier harness (``peers_minsum.jsonl``,
``peers_minmax.jsonl``) are read by ``published`` (:mod:`benchmarks._peers_published`).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import uuid
from pathlib import Path
from typing import NamedTuple

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import sine_jax as sj  # noqa: E402
from benchmarks import _peers_published  # noqa: E402
from benchmarks._common import commit, machine  # noqa: E402
from benchmarks._live_peers import (  # noqa: E402
    HGS,
    LKH3,
    PYVRP,
    PeerRun,
    hgs_cvrp,
    lkh3_binary,
    lkh3_mtsp,
    pyvrp_eps,
)
from benchmarks.front import append, load  # noqa: E402

#: (name, instance, m, mode): mode "s" = shared depot node 0, "p" = per-robot depots.
MINSUM_CELLS = [
    ("eil51-2s", "eil51", 2, "s"),
    ("berlin52-4s", "berlin52", 4, "s"),
    ("eil76-8s", "eil76", 8, "s"),
    ("rat99-4s", "rat99", 4, "s"),
    ("d198-8s", "d198", 8, "s"),
    ("lin318-4s", "lin318", 4, "s"),
    ("rat783-8s", "rat783", 8, "s"),
    ("pr1002-4s", "pr1002", 4, "s"),
    ("antarctica-50-2p", "antarctica-50", 2, "p"),
    ("antarctica-50-4p", "antarctica-50", 4, "p"),
    ("antarctica-50-8p", "antarctica-50", 8, "p"),
    ("antarctica-70-4p", "antarctica-70", 4, "p"),
    ("st70-2p", "st70", 2, "p"),
    ("kroA150-4p", "kroA150", 4, "p"),
    ("pcb442-8p", "pcb442", 8, "p"),
    ("pr1002-2p", "pr1002", 2, "p"),
]
#: LKH-3's published min-max values (depot node 1, no bounds; research/bks.md).
LKH3_MINMAX = {
    ("lin318", 3): 15663.54,
    ("lin318", 5): 11288.52,
    ("rat783", 3): 3064.01,
    ("rat783", 5): 1968.76,
    ("rat783", 10): 1317.36,
    ("pcb1173", 3): 19556.70,
    ("pcb1173", 5): 12357.02,
    ("pcb1173", 10): 7525.07,
}
#: LKH-3's published min-max values of held-out cells (research/bks.md), shown beside the live runs.
LKH3_PUBLISHED = {**LKH3_MINMAX, ("fnl4461", 10): 19767.17}
#: Robots of the held-out min-max and min-sum cells.
MINMAX_M = (3, 5, 10, 20)
MINSUM_M = (3, 5, 8)
#: Targets of the held-out instances, inclusive, and the group size of the rule.
HELD_OUT_TARGETS = (200, 6000)
HELD_OUT_STRIDE = 3
#: TSPLIB instances with 200 … 6 000 targets named in this repository (``git grep -w``,
#: 2026-12-25), and where; variants of a named instance count as named.
EXCLUDED = {
    "gil262": "benchmarks/front.py",
    "a280": "benchmarks/front.py",
    "lin318": "peers.py (dev), front.py, sine_plus.py, experiments",
    "linhp318": "the Hamiltonian-path variant of lin318 (sine_jax/problem/tsplib.py)",
    "fl417": "experiments/configs/tsplib.toml",
    "pcb442": "peers.py (dev), front.py, baselines_bench.py, experiments",
    "d493": "benchmarks/front.py",
    "pa561": "benchmarks/front.py",
    "u574": "experiments/configs/tsplib.toml",
    "rat783": "peers.py (dev), front.py, sine_plus.py, experiments",
    "dsj1000": "benchmarks/front.py",
    "dsj1000ceil": "the CEIL_2D variant of dsj1000",
    "pr1002": "peers.py (dev), front.py, quality.py, sine_plus.py, experiments",
    "u1060": "experiments/configs/tsplib.toml",
    "vm1084": "experiments/configs/tsplib.toml",
    "pcb1173": "peers.py (dev), sine_plus.py, experiments",
    "d1291": "sine_plus.py, experiments",
    "rl1304": "experiments/configs/tsplib.toml",
    "fl1400": "experiments/configs/tsplib.toml",
    "u1432": "experiments/configs/tsplib.toml",
    "fl1577": "benchmarks/speed.py, priors_bench.py, experiments",
    "rl5915": "benchmarks/speed.py, sine_jax/layout.py",
}
#: :func:`held_out_rule` on the TSPLIB folder of 2026-12-25 (tests/test_peers_harness.py checks it
#: where the data is present).
HELD_OUT_INSTANCES = ("tsp225", "pr299", "p654", "nrw1379", "u1817", "u2152", "fnl4461")
#: Seeds of both panels, and the budget rule's threshold (targets) and budgets (s).
SEEDS = (0, 1, 2)
SMALL_TARGETS, SMALL_T, LARGE_T = 1000, 60.0, 300.0
DEFAULT_STORE = ROOT / "benchmarks" / "peers.jsonl.gz"
#: Where ``benchmarks/build_lkh3.sh`` puts LKH-3 by default: used when neither ``--lkh`` nor
#: ``$LKH3_BIN`` names a binary.
LKH3_BUILT = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sine_jax/lkh3/LKH-3.0.8/LKH"
#: ``--peers`` keys and the peers' names.
PEER_KEYS = {"lkh3": LKH3, "hgs": HGS, "pyvrp": PYVRP}


class Cell(NamedTuple):
    """One cell: ``part`` "minmax" (λ = 0) or "minsum" (λ = 1); ``depots`` "s" (node 0) or "p"
    (nodes 0 … m−1); ``split`` "dev" or "held-out"."""

    name: str
    instance: str
    m: int
    part: str
    depots: str
    split: str


# ------------------------------------------------------------------------------ panels
def budget(targets: int) -> float:
    """The panel's wall seconds per run: 60 up to :data:`SMALL_TARGETS` targets, 300 above."""
    return SMALL_T if targets <= SMALL_TARGETS else LARGE_T


def tsplib_sizes(folders: str | None = None) -> dict[str, int]:
    """``{name: DIMENSION}`` of the ``TYPE : TSP`` files in ``folders`` (``os.pathsep``-separated;
    default ``$SINE_JAX_DATA``), read from their headers."""
    sizes: dict[str, int] = {}
    for folder in (folders if folders is not None else os.environ.get("SINE_JAX_DATA", "")).split(os.pathsep):
        if not folder or not Path(folder).is_dir():
            continue
        for f in sorted(Path(folder).glob("*.tsp")):
            head: dict[str, str] = {}
            with f.open(errors="replace") as fh:
                for line in fh:
                    if ":" not in line or line.strip().endswith("_SECTION"):
                        break
                    k, v = line.split(":", 1)
                    head[k.strip().upper()] = v.strip()
            if head.get("TYPE", "").split()[:1] == ["TSP"] and head.get("DIMENSION", "").isdigit():
                sizes.setdefault(f.stem, int(head["DIMENSION"]))
    return sizes


def held_out_rule(
    sizes: dict[str, int],
    excluded=EXCLUDED,
    targets: tuple[int, int] = HELD_OUT_TARGETS,
    stride: int = HELD_OUT_STRIDE,
) -> list[str]:
    """The held-out instances: of ``sizes`` (``{name: nodes}``), those with ``targets[0] ≤ nodes − 1
    ≤ targets[1]`` not in ``excluded`` and not in a panel of :data:`MINSUM_CELLS` /
    :data:`LKH3_MINMAX`, sorted by (nodes, name), cut into consecutive groups of ``stride``; the
    middle one (index ``stride // 2``) of each group (a short last group gives its own middle)."""
    if stride < 1:
        raise ValueError(f"stride: expected >= 1, got {stride}")
    dev = {c[1] for c in MINSUM_CELLS} | {i for i, _ in LKH3_MINMAX}
    pool = sorted(
        (n, name)
        for name, n in sizes.items()
        if targets[0] <= n - 1 <= targets[1] and name not in excluded and name not in dev
    )
    return [pool[min(g + stride // 2, len(pool) - 1)][1] for g in range(0, len(pool), stride)]


def dev_cells() -> list[Cell]:
    """The development panel, in its table order."""
    cells = [Cell(c[0], c[1], c[2], "minsum", c[3], "dev") for c in MINSUM_CELLS]
    return cells + [Cell(f"{i}-{m}", i, m, "minmax", "s", "dev") for (i, m) in LKH3_MINMAX]


def held_out_cells(instances=HELD_OUT_INSTANCES) -> list[Cell]:
    """The held-out panel: per instance its min-max cells (``NAME-m``), then its min-sum cells
    (``NAME-ms``)."""
    cells = []
    for i in instances:
        cells += [Cell(f"{i}-{m}", i, m, "minmax", "s", "held-out") for m in MINMAX_M]
        cells += [Cell(f"{i}-{m}s", i, m, "minsum", "s", "held-out") for m in MINSUM_M]
    return cells


def panel_cells(panel: str) -> list[Cell]:
    """``"dev"``, ``"held-out"`` or ``"all"`` (held-out first)."""
    if panel not in ("dev", "held-out", "all"):
        raise ValueError(f"panel: 'dev', 'held-out' or 'all', got {panel!r}")
    return (held_out_cells() if panel != "dev" else []) + (dev_cells() if panel != "held-out" else [])


def select_cells(panel: str, spec: str | None) -> list[Cell]:
    """The panel's cells, or those of them named in ``spec`` (comma-separated cell or instance
    names: an instance selects all its cells of the panel)."""
    cells = panel_cells(panel)
    if not spec:
        return cells
    want = spec.split(",")
    names = {c.name for c in cells} | {c.instance for c in cells}
    bad = [w for w in want if w not in names]
    if bad:
        raise SystemExit(
            f"--cells: not in the {panel} panel: {bad}; `peers.py cells --panel {panel}` lists them"
        )
    return [c for c in cells if c.name in want or c.instance in want]


def minsum_problem(instance: str, m: int, mode: str):
    """A min-sum cell's problem: bounds 1 … ⌈targets/m⌉, shared depot 0 or per-robot depots."""
    if instance.startswith("antarctica-"):
        from experiments import antarctica  # the scenario's generator, for its cells only

        inst, depots = antarctica.instance(int(instance.split("-")[1]), m)
    else:
        inst = sj.load_tsplib(instance)
        depots = list(range(m))
    dep = 0 if mode == "s" else depots
    n_t = inst.n - (1 if mode == "s" else m)
    return sj.Problem(inst, m, dep, min_targets=1, max_targets=-(-n_t // m))


def cell_problem(cell: Cell):
    """The cell's :class:`sine_jax.Problem`."""
    if cell.part == "minmax":
        return sj.Problem(sj.load_tsplib(cell.instance), cell.m, depots=0)
    return minsum_problem(cell.instance, cell.m, cell.depots)


def cell_targets(cell: Cell, sizes: dict[str, int]) -> int:
    """The cell's number of targets, from the TSPLIB header where there is one."""
    if cell.instance in sizes:
        return sizes[cell.instance] - (1 if cell.depots == "s" else cell.m)
    return cell_problem(cell).n_targets


def cell_peers(cell: Cell, keys: list[str] | None = None) -> list[str]:
    """The peers' names for ``cell``: LKH-3 on min-max cells; HGS-CVRP and PyVRP ILS on min-sum
    cells (and LKH-3 MINSUM when ``keys`` names ``lkh3``). ``keys``: ``--peers``, ``None`` = all
    of the defaults."""
    names = [LKH3] if cell.part == "minmax" else [HGS, PYVRP]
    if keys is None:
        return names
    want = [PEER_KEYS[k] for k in keys]
    extra = [LKH3] if cell.part == "minsum" and LKH3 in want else []
    return [p for p in names + extra if p in want]


# ------------------------------------------------------------------------------ runs
def run_peer(peer: str, cell: Cell, prob, T: float, seed: int, binary: str | None) -> PeerRun:
    """One peer run (a crash of the harness around it is a failed row too)."""
    t0 = time.perf_counter()
    try:
        if peer == LKH3:
            return lkh3_mtsp(prob, "MINMAX" if cell.part == "minmax" else "MINSUM", T, seed, binary)
        if peer == HGS:
            return hgs_cvrp(prob, T, seed)
        if peer == PYVRP:
            return pyvrp_eps(prob, None, T, seed)
    except Exception as e:  # a row, never a stop
        run = PeerRun(peer, cell.part.upper(), None, T, wall=time.perf_counter() - t0)
        run.error = f"{type(e).__name__}: {e}"
        return run
    raise ValueError(f"peer: expected one of {sorted(PEER_KEYS.values())}, got {peer!r}")


def run_ours(prob, lam: float, seconds: float, seed: int) -> dict:
    """sine+ with defaults for ``seconds``; its row's fields (routes re-scored by ``sj.evaluate``).
    Raises ``KeyboardInterrupt`` when the run was interrupted (Ctrl-C / SIGTERM: store nothing)."""
    out: dict = {"time_limit": seconds, "status": "failed", "error": "", "routes": None}
    out.update(total=None, max=None)
    t0 = time.perf_counter()
    try:
        res = sj.solve(prob, "sine+", lam=lam, time_limit=seconds, seed=seed)
    except Exception as e:  # our failure is a row
        out.update(wall=time.perf_counter() - t0, error=f"{type(e).__name__}: {e}")
        return out
    out["wall"] = time.perf_counter() - t0
    if res.stop_reason == "interrupted":
        raise KeyboardInterrupt(f"sine+ interrupted after {res.runtime:.1f} s")
    out.update(stop_reason=res.stop_reason, routes=[[int(x) for x in r] for r in res.routes])
    out.update(reported_total=float(res.total), reported_max=float(res.max), runtime=float(res.runtime))
    out.update(compile_time=float(res.compile_time), prepare_time=float(res.prepare_time))
    try:
        ev = sj.evaluate(prob, list(res.routes))
        out.update(status="ok", total=float(ev.total), max=float(ev.max))
    except ValueError as e:
        out.update(status="infeasible", error=f"sine_jax.evaluate: {e}")
        ev = sj.evaluate(prob, list(res.routes), check=False)
        out.update(total=float(ev.total), max=float(ev.max))
    return out


def store_state(rows: list[dict]) -> tuple[set, dict]:
    """``(done, pending)`` of a store: the (cell, seed, time, peer) keys that need nothing more
    (an ``ours`` row, or a "not applicable" peer), and the latest peer row of each key whose
    sine+ run is missing (status ok, infeasible or failed)."""
    done, pending = set(), {}
    for r in rows:
        key = (r.get("cell"), r.get("seed"), r.get("time"), r.get("peer"))
        if r.get("kind") == "ours" or (r.get("kind") == "peer" and r["status"] == "not applicable"):
            done.add(key)
        elif r.get("kind") == "peer" and r["status"] in ("ok", "infeasible", "failed"):
            pending[key] = r
    return done, {k: v for k, v in pending.items() if k not in done}


def _given(peer_row: dict) -> float:
    """sine+'s time limit: the peer's measured wall time when it returned routes, else its budget."""
    return float(peer_row["wall"]) if peer_row.get("routes") is not None else float(peer_row["budget"])


def _base(cell: Cell, prob, seed: int, T: float, peer: str, stamp: dict) -> dict:
    return dict(
        cell=cell.name,
        instance=cell.instance,
        n=prob.instance.n,
        targets=prob.n_targets,
        m=cell.m,
        part=cell.part,
        depots=cell.depots,
        split=cell.split,
        seed=seed,
        time=T,
        peer=peer,
        load=os.getloadavg()[0],  # the machine's 1-minute load average as the pair starts
        **stamp,
    )


def _show(cell: Cell, seed: int, who: str, row: dict) -> None:
    v = row.get("max" if cell.part == "minmax" else "total")
    val = f"{v:.2f}" if v is not None else "–"
    print(
        f"  {cell.name:16s} seed {seed} {who:16s} {row['status']:14s} {val:>12s} in "
        f"{row.get('wall', 0.0):.1f} s {row.get('error', '')[:80]}",
        flush=True,
    )


def warm_up(prob, lam: float, seed: int) -> dict:
    """An untimed 1-s sine+ solve (fills the compile caches); its wall time, or its error (the
    timed run that follows then fails as a row of its own)."""
    tw = time.perf_counter()
    try:
        res = sj.solve(prob, "sine+", lam=lam, time_limit=1.0, seed=seed)
    except Exception as e:
        return {"warmup_wall": time.perf_counter() - tw, "warmup_error": f"{type(e).__name__}: {e}"}
    if res.stop_reason == "interrupted":
        raise KeyboardInterrupt("sine+ interrupted in the warm-up")
    return {"warmup_wall": time.perf_counter() - tw}


def run_pair(cell: Cell, prob, seed: int, T: float, peer: str, pending: dict | None, ctx: dict) -> None:
    """The peer run (or its stored row, ``pending``) and the sine+ run it pairs with, each
    appended to the store as it ends; ``ctx``: store, binary, stamp, warm-up state."""
    attempt = uuid.uuid4().hex[:12]
    base = _base(cell, prob, seed, T, peer, ctx["stamp"])
    if pending is None:
        run = run_peer(peer, cell, prob, T, seed, ctx["binary"])
        pending = {"kind": "peer", **base, "attempt": attempt, **run.record()}
        append(ctx["store"], pending)
    _show(cell, seed, peer, pending)
    if pending["status"] in ("unavailable", "not applicable"):
        return
    lam = 0.0 if cell.part == "minmax" else 1.0
    row = {"kind": "ours", **base, "attempt": pending["attempt"]}
    if ctx["warmup"] and cell.name not in ctx["warm"]:
        row.update(warm_up(prob, lam, seed))
        ctx["warm"].add(cell.name)
    row.update(run_ours(prob, lam, _given(pending), seed))
    append(ctx["store"], row)
    _show(cell, seed, "sine+", row)


def plan(cells: list[Cell], seeds: list[int], keys, T_override, rows: list[dict]) -> list[tuple]:
    """The (cell, seed, T, peer, pending row or None) runs still to do, in order."""
    sizes = tsplib_sizes()
    done, pending = store_state(rows)
    todo = []
    for cell in cells:
        T = float(T_override) if T_override else budget(cell_targets(cell, sizes))
        for seed in seeds:
            for peer in cell_peers(cell, keys):
                key = (cell.name, seed, T, peer)
                if key not in done:
                    todo.append((cell, seed, T, peer, pending.get(key)))
    return todo


def _expected(cell: Cell, T: float, peer: str, pending: dict | None) -> float:
    """Wall seconds a planned pair should take: none where the peer cannot take the cell."""
    if cell.depots != "s" and peer in (LKH3, HGS):
        return 0.0
    return T if pending is not None else 2 * T


def panel(args) -> int:
    store = Path(args.store or DEFAULT_STORE)
    binary = lkh3_binary(args.lkh) or lkh3_binary(LKH3_BUILT)
    seeds = [int(s) for s in args.seeds.split(",")]
    keys = args.peers.split(",") if args.peers else None
    if keys and not set(keys) <= set(PEER_KEYS):
        raise SystemExit(f"--peers: expected some of {sorted(PEER_KEYS)}, got {keys}")
    cells = select_cells(args.panel, args.cells)
    todo = plan(cells, seeds, keys, args.time, load(store))
    est = sum(_expected(c, T, peer, p) for c, _, T, peer, p in todo)
    print(
        f"# peers {args.panel}: {len(cells)} cells, seeds {seeds}; {len(todo)} (peer, sine+) pairs to "
        f"run, about {est / 3600:.1f} h; LKH-3 {binary or 'unavailable'}; store {store}",
        flush=True,
    )
    if args.dry_run:
        for cell, seed, T, peer, p in todo:
            only = " (sine+ only: the peer's row is stored)" if p else ""
            print(f"  {cell.name:16s} {cell.split:8s} seed {seed} T {T:g} s {peer}{only}")
        return 0
    stamp = {"commit": commit(), "machine": machine(), "lkh3": binary}
    ctx = {"store": store, "binary": binary, "stamp": stamp, "warmup": args.warmup, "warm": set()}
    prob, name = None, None
    for cell, seed, T, peer, pending in todo:
        if cell.name != name:
            prob, name = cell_problem(cell), cell.name
        run_pair(cell, prob, seed, T, peer, pending, ctx)
    return table(args)


# ------------------------------------------------------------------------------ table
def _gmean(xs) -> float:
    return float(np.exp(np.mean(np.log(np.asarray(xs, dtype=np.float64)))))


def pairs(rows: list[dict], time: float | None = None) -> dict:
    """``{(cell, seed, T, peer): {"peer": row, "ours": row}}``: per key the latest ``ours`` row
    and the peer row of its attempt (no ``ours`` row: the latest peer row); only the budget
    rule's ``T`` per cell (``time``: only that ``T`` instead)."""
    out: dict = {}
    peer_rows: dict = {}
    for r in rows:
        if r.get("kind") not in ("peer", "ours"):
            continue
        rule = budget(int(r["targets"])) if time is None else float(time)
        if float(r["time"]) != rule:
            continue
        key = (r["cell"], r["seed"], r["time"], r["peer"])
        out.setdefault(key, {})[r["kind"]] = r
        if r["kind"] == "peer":
            peer_rows[(key, r.get("attempt"))] = r
    for key, pr in out.items():
        if "ours" in pr and (key, pr["ours"].get("attempt")) in peer_rows:
            pr["peer"] = peer_rows[(key, pr["ours"].get("attempt"))]
    return out


def _metric(cell_part: str) -> str:
    return "max" if cell_part == "minmax" else "total"


def _failed(prs: list[dict], side: str) -> int:
    return sum(1 for p in prs if side in p and p[side]["status"] in ("failed", "infeasible"))


def cell_row(prs: list[dict], T: float) -> dict:
    """One (cell, T, peer) of :func:`cell_rows` from its seeds' pairs."""
    first = next(iter(prs[0].values()))
    metric = _metric(first["part"])
    both = [p for p in prs if "ours" in p and p["peer"]["status"] == "ok" and p["ours"]["status"] == "ok"]
    rec = {k: first[k] for k in ("cell", "instance", "n", "m", "part", "depots", "split", "peer")}
    rec.update(T=T, seeds=len(prs), compared=len(both))
    rec.update(failed_ours=_failed(prs, "ours"), failed_peer=_failed(prs, "peer"))
    status = [p["peer"]["status"] for p in prs if "peer" in p]
    rec.update(unavailable=status.count("unavailable"), not_applicable=status.count("not applicable"))
    if both:
        rec["ours"] = float(np.mean([p["ours"][metric] for p in both]))
        rec["peer_value"] = float(np.mean([p["peer"][metric] for p in both]))
        rec["ratio"] = _gmean([p["ours"][metric] / p["peer"][metric] for p in both])
        rec["wall_peer"] = float(np.mean([p["peer"]["wall"] for p in both]))
        rec["wall_ours"] = float(np.mean([p["ours"]["wall"] for p in both]))
    return rec


def cell_rows(paired: dict) -> list[dict]:
    """Per (cell, T, peer): the seeds, the means of both sides where both are feasible, the
    cell's ratio (geometric mean over those seeds), the mean walls and the failed rows."""
    by: dict = {}
    for (cell, _seed, T, peer), pr in paired.items():
        by.setdefault((cell, T, peer), []).append(pr)
    return [cell_row(prs, key[1]) for key, prs in by.items()]


def headline(cells: list[dict], split: str) -> list[str]:
    """One line per (objective, peer) of ``split``: geometric mean sine+/peer over the cells,
    the worst cell, the (cell, seed) pairs compared and the failed rows of either side."""
    lines = []
    label = {"minmax": "min-max", "minsum": "min-sum"}
    for part in ("minmax", "minsum"):
        for peer in (LKH3, HGS, PYVRP):
            cs = [c for c in cells if c["split"] == split and c["part"] == part and c["peer"] == peer]
            if not cs or all(c["not_applicable"] == c["seeds"] for c in cs):
                continue
            rated = [c for c in cs if "ratio" in c]
            fo, fp = sum(c["failed_ours"] for c in cs), sum(c["failed_peer"] for c in cs)
            ua = sum(c["unavailable"] for c in cs)
            head = f"{split} {label[part]} vs {peer}: "
            if rated:
                worst = max(rated, key=lambda c: c["ratio"])
                runs = sum(c["compared"] for c in rated)
                head += (
                    f"sine+/peer {_gmean([c['ratio'] for c in rated]):.4f} (geometric mean over "
                    f"{len(rated)} cells, {runs} runs a side), "
                    f"worst cell {worst['cell']} {worst['ratio']:.4f}"
                )
            else:
                head += "no cell with both sides feasible"
            head += f"; failed or infeasible rows: sine+ {fo}, peer {fp}" + (
                f", unavailable {ua}" if ua else ""
            )
            lines.append(head)
    return lines


def _val(c: dict, k: str, f: str = "{:.2f}") -> str:
    return f.format(c[k]) if k in c else "–"


def _table_lines(cells: list[dict], split: str) -> list[str]:
    out = [
        "| cell | n | m | objective | depots | T s | peer | seeds compared | sine+ | peer | sine+/peer | "
        "wall peer / sine+ s | failed sine+ / peer | LKH-3 published |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = {c.name: i for i, c in enumerate(panel_cells("all"))}
    peer_order = {LKH3: 0, HGS: 1, PYVRP: 2}
    for c in sorted(
        (c for c in cells if c["split"] == split),
        key=lambda c: (order.get(c["cell"], 1e9), peer_order[c["peer"]]),
    ):
        if c["not_applicable"] == c["seeds"]:
            continue
        pub = LKH3_PUBLISHED.get((c["instance"], c["m"])) if c["part"] == "minmax" else None
        walls = f"{c['wall_peer']:.1f} / {c['wall_ours']:.1f}" if "wall_peer" in c else "–"
        note = f" ({c['unavailable']} unavailable)" if c["unavailable"] else ""
        out.append(
            f"| {c['cell']} | {c['n']} | {c['m']} | {'max' if c['part'] == 'minmax' else 'total'} | "
            f"{'shared' if c['depots'] == 's' else 'per-robot'} | {c['T']:g} | {c['peer']} | "
            f"{c['compared']} of {c['seeds']}{note} | {_val(c, 'ours')} | {_val(c, 'peer_value')} | "
            f"{_val(c, 'ratio', '{:.4f}')} | {walls} | {c['failed_ours']} / {c['failed_peer']} | "
            f"{pub if pub is not None else '–'} |"
        )
    return out


def table(args) -> int:
    """Print the held-out headline and table, then the development figures (``args.panel``
    selects; ``args.time``: only runs of that budget instead of the rule's)."""
    store = Path(args.store or DEFAULT_STORE)
    cells = cell_rows(pairs(load(store), getattr(args, "time", None)))
    which = getattr(args, "panel", "all") or "all"
    for split, title in (("held-out", "Held-out panel"), ("dev", "Development panel")):
        if which not in ("all", split):
            continue
        n_cells = len(panel_cells(split))
        stored = len({c["cell"] for c in cells if c["split"] == split})
        print(f"### {title} ({stored} of {n_cells} cells with stored runs)\n")
        lines = headline(cells, split)
        print("\n".join(f"- {line}" for line in lines) if lines else "- no runs stored")
        if stored:
            print()
            print("\n".join(_table_lines(cells, split)))
        print()
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=["cells", "run", "table", "published"])
    ap.add_argument("--panel", default=None, help="held-out (run's default), dev or all (table's default)")
    ap.add_argument("--cells", default=None, help="run: only these cells (or instances) of the panel")
    ap.add_argument("--seeds", default=",".join(map(str, SEEDS)))
    ap.add_argument(
        "--peers",
        default=None,
        help=f"run: some of {','.join(PEER_KEYS)} (default: lkh3 on min-max, hgs,pyvrp on min-sum)",
    )
    ap.add_argument(
        "--time", type=float, default=None, help="seconds per peer run instead of the rule (smoke runs)"
    )
    ap.add_argument("--lkh", default=None, help="the LKH-3 binary (default $LKH3_BIN, else build_lkh3.sh's)")
    ap.add_argument(
        "--store", default=None, help=f"gzip JSONL store (default {DEFAULT_STORE.relative_to(ROOT)})"
    )
    ap.add_argument("--dry-run", action="store_true", help="run: print what would run, run nothing")
    ap.add_argument(
        "--warmup",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="run: an untimed 1-s sine+ solve per cell first",
    )
    ap.add_argument(
        "--part", choices=["minsum", "minmax"], default="minsum", help="published: which old store"
    )
    ap.add_argument("--figure", default=None, help="published: write the gap-vs-n figure (PNG)")
    args = ap.parse_args(argv)
    if args.command == "published":
        store = Path(args.store or ROOT / "benchmarks" / _peers_published.STORES[args.part])
        return _peers_published.table(args, args.part, store, MINSUM_CELLS, LKH3_MINMAX)
    if args.command == "table":
        args.panel = args.panel or "all"
        return table(args)
    args.panel = args.panel or "held-out"
    if args.command == "cells":
        return print_cells(args.panel)
    if args.time is not None and not args.time > 0:
        raise SystemExit(f"--time: expected > 0, got {args.time}")
    return panel(args)


def print_cells(which: str) -> int:
    """The panel's cells with their targets, budget and peers, and the total wall time."""
    sizes = tsplib_sizes()
    total = 0.0
    print("| cell | split | instance | targets | m | objective | T s | peers |")
    print("|---|---|---|---|---|---|---|---|")
    for c in panel_cells(which):
        t = cell_targets(c, sizes)
        T, peers = budget(t), cell_peers(c)
        runs = [p for p in peers if c.depots == "s" or p == PYVRP]  # one depot: LKH-3, HGS-CVRP
        total += T * 2 * len(SEEDS) * len(runs)
        obj = "max" if c.part == "minmax" else "total"
        names = ", ".join(p if p in runs else f"{p} (not applicable)" for p in peers)
        print(f"| {c.name} | {c.split} | {c.instance} | {t} | {c.m} | {obj} | {T:g} | {names} |")
    rule = held_out_rule(sizes) if sizes else None
    n = len(panel_cells(which))
    print(f"\n{n} cells × {len(SEEDS)} seeds: about {total / 3600:.1f} h of runs (peer, then sine+)")
    if rule is not None and which != "dev":
        same = (
            "= HELD_OUT_INSTANCES" if tuple(rule) == HELD_OUT_INSTANCES else "DIFFERS from HELD_OUT_INSTANCES"
        )
        print(f"held-out rule on $SINE_JAX_DATA: {', '.join(rule)} ({same})")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt as e:  # the store keeps every finished run; a rerun resumes
        print(f"peers: stopped ({e or 'interrupted'}); the runs already stored are kept", file=sys.stderr)
        sys.exit(130)
