"""The tables of the first peer stores, ``benchmarks/peers_minsum.jsonl`` (sine+ against PyVRP,
min-sum with depots, 30 s and 120 s) and ``benchmarks/peers_minmax.jsonl`` (sine+ against LKH-3's
*published* min-max values, 120 s), kept readable after ``benchmarks/peers.py`` moved to live peers.

    python benchmarks/peers.py published --part minsum|minmax [--time T] [--figure F.png]

Those stores were written by the harness before issue #35 (no routes stored; PyVRP's distances
scaled to 1e5–1e6 against its load-penalty cap of 1e5 with ``PenaltyBoundWarning`` silenced, which
can leave it without a feasible solution on tight capacities; LKH-3 not run, its values copied
from its result files; a failed sine+ run left out of the table). Their rows are read as they
are; nothing appends to them any more.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: The old stores, by part.
STORES = {"minsum": "peers_minsum.jsonl", "minmax": "peers_minmax.jsonl"}


def load(store: Path) -> list[dict]:
    """Every row of a plain JSONL store (a torn last line is dropped)."""
    if not store.is_file():
        return []
    out = []
    for line in store.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            continue  # a torn last line of an interrupted run
    return out


def _minsum_row(cell, T, rs, metric) -> tuple[str, float | None, tuple | None]:
    ours = {r["seed"]: r.get(metric) for r in rs if r["solver"] == "sine+" and r["feasible"]}
    n, m, mode = rs[0]["n"], rs[0]["m"], rs[0]["mode"]
    depots = "shared" if mode == "s" else "per-robot"
    peer = {r["seed"]: r.get(metric) for r in rs if r["solver"] == "pyvrp" and r["feasible"]}
    common = sorted(set(ours) & set(peer))
    if not common:
        failed = [r for r in rs if r["solver"] == "pyvrp" and not r["feasible"]]
        if ours and failed:  # sine+ solved it, PyVRP did not: shown, not in the means
            why = failed[0].get("error", "")[:70]
            return (
                f"| {cell} | {n} | {m} | {depots} | {T:g} | {len(ours)} | "
                f"{np.mean(list(ours.values())):.2f} | no feasible solution ({why}) | – | – |",
                None,
                None,
            )
        return "", None, None
    ratio = float(np.exp(np.mean([np.log(ours[s] / peer[s]) for s in common])))
    ort = [r.get(metric) for r in rs if r["solver"] == "ortools" and r["feasible"]]
    row = (
        f"| {cell} | {n} | {m} | {depots} | {T:g} | {len(common)} | "
        f"{np.mean([ours[s] for s in common]):.2f} | {np.mean([peer[s] for s in common]):.2f} | "
        f"{ratio:.4f} | {f'{np.mean(ort):.2f}' if ort else '–'} |"
    )
    return row, ratio, (n, 100 * (ratio - 1))


def _minmax_row(cell, T, rs, metric, published: dict) -> tuple[str, float | None, tuple | None]:
    ours = {r["seed"]: r.get(metric) for r in rs if r["solver"] == "sine+" and r["feasible"]}
    n, m = rs[0]["n"], rs[0]["m"]
    best = published[(rs[0]["instance"], m)]
    if not ours:
        return "", None, None
    v = float(np.mean(list(ours.values())))
    gap = 100 * (v / best - 1)
    ort = [r.get(metric) for r in rs if r["solver"] == "ortools" and r["feasible"]]
    ort_s = f"{np.mean(ort):.2f}" if ort else "–"
    row = f"| {cell} | {n} | {m} | {T:g} | {best} | {v:.2f} | {gap:+.2f} | {ort_s} |"
    return row, gap, (n, gap)


def table(args, part: str, store: Path, minsum_cells: list, published: dict) -> int:
    """Print the old markdown table of ``store`` (``part`` ``"minsum"`` or ``"minmax"``):
    ``minsum_cells`` and ``published`` (LKH-3's min-max values) order the cells; ``args.time``
    (``None``: all) selects the budget, ``args.figure`` (or ``None``) draws the gap against n."""
    recs = [r for r in load(store) if args.time is None or r["time"] == args.time]
    metric = "total" if part == "minsum" else "max"
    by: dict = {}
    for r in recs:
        by.setdefault((r["cell"], r["time"]), []).append(r)
    order = {c[0]: i for i, c in enumerate(minsum_cells)} | {
        f"{i}-{m}": k for k, (i, m) in enumerate(published)
    }
    rows, ratios, points = [], [], []
    for (cell, T), rs in sorted(by.items(), key=lambda kv: (kv[0][1], order.get(kv[0][0], 99), kv[0][0])):
        if part == "minsum":
            row, ratio, point = _minsum_row(cell, T, rs, metric)
        else:
            row, ratio, point = _minmax_row(cell, T, rs, metric, published)
        if row:
            rows.append(row)
        if ratio is not None:
            ratios.append(ratio)
            points.append(point)
    if part == "minsum":
        print("| cell | n | m | depots | T s | seeds | sine+ total | PyVRP total | sine+/PyVRP | OR-Tools |")
        print("|---|---|---|---|---|---|---|---|---|---|")
    else:
        print("| cell | n | m | T s | LKH-3 published | sine+ max | gap % | OR-Tools max |")
        print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    if ratios and part == "minsum":
        g = float(np.exp(np.mean(np.log(ratios))))
        print(f"\ngeometric mean sine+/PyVRP {g:.4f}; worst cell {max(ratios):.4f}; {len(ratios)} cells")
    elif ratios:
        print(
            f"\nmean gap to LKH-3 {np.mean(ratios):+.2f} %, worst {max(ratios):+.2f} %; {len(ratios)} cells"
        )
    if getattr(args, "figure", None) and points:
        _figure(args.figure, points, part)
    return 0


def _figure(path: str, points: list, part: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.scatter([p[0] for p in points], [p[1] for p in points], s=18)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("nodes n")
    ax.set_ylabel("sine+ gap % (vs PyVRP)" if part == "minsum" else "sine+ gap % (vs LKH-3)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    print(f"wrote {path}")
