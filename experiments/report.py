"""Reports from ``DIR/results.jsonl`` alone: Markdown + LaTeX tables, CSV, figures.

``python -m experiments report DIR`` writes into ``DIR``:

* ``report.md`` / ``report.tex``: every table, with the budget, the machine and the dates at
  the top of each table;
* ``cells.csv``: every table cell in long format (mean, std, n, marker, p, paper value …);
* per kind: ``friedman.csv`` (tables), ``front.csv`` (pareto), figures (``*.png``).

Kinds (the record's ``kind``, set by the config):

* ``tables`` — the paper's comparison tables: total and max, one table per team size
  (``layout = "by_instance"``, TSPLIB) or per instance (``"by_robots"``, Antarctica), markers
  by :func:`sine_jax.stats.compare_to_best`, the paper's value beside ours, paper cells with
  impossible means flagged (†); Friedman ranks per team size and overall with the Holm
  post-hoc; route maps for lat/lon studies.
* ``ablation`` — κ × team size tables per instance, markers against the best κ of a column.
* ``pareto`` — per-λ means and the non-dominated runs of every algorithm; a figure.
* ``routes`` — one figure with a route panel per algorithm; a total/max table.
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np

from sine_jax import stats as S
from sine_jax.problem.instance import length_unit

from . import paper
from .instances import build_problem
from .store import read_manifest, read_records

ORDER = ["sine", "sine+", "aco", "ar-aco", "dl-aco", "ie-aco", "smooth-aco", "mmas", "acs", "ga", "sa"]
NAMES = {**paper.PAPER_NAMES, "sine+": "SINE+", "mmas": "MMAS", "acs": "ACS", "ga": "GA", "sa": "SA"}
MARKER_NOTE = (
    "Markers: two-sided Wilcoxon signed-rank test (runs paired by seed, α = 0.05) of every "
    "algorithm against the best mean of its row: ▲ best and significantly better than all others, "
    "◆ not significantly different from the best (or the best when something ties with it), "
    "▼ significantly worse. Best mean in bold. With fewer than 6 paired runs no difference can be "
    "significant. The bottom row counts ▲/▼/◆."
)


def name(alg: str) -> str:
    return NAMES.get(alg, alg)


def _order_algs(algs) -> list:
    algs = list(dict.fromkeys(algs))
    return [a for a in ORDER if a in algs] + sorted(a for a in algs if a not in ORDER)


def _fmt_paper(v) -> str:
    return "" if v is None else f"paper {S.fmt_mean_std(v[0], v[1])}"


# ------------------------------------------------------------------------------ header
def header_lines(recs: list, manifest: dict | None = None) -> list:
    """Budget, machine, dates and versions of a set of records (printed atop each table)."""
    r0 = recs[0]
    budgets = sorted({r.get("budget", "?") for r in recs})
    ants = sorted({r["n_ants"] for r in recs})
    iters = sorted({r["n_iters"] for r in recs})
    seeds = sorted({r["seed"] for r in recs})
    per_cell = defaultdict(set)
    for r in recs:
        per_cell[
            (r["instance"], r["robots"], r["algorithm"], json.dumps(r["parameters"], sort_keys=True))
        ].add(r["seed"])
    counts = sorted({len(v) for v in per_cell.values()})
    mach = r0.get("machine", {})
    dates = sorted(r.get("finished_at", "") for r in recs)
    batches = {}
    for r in recs:
        batches[
            (r["instance"], r["robots"], r["algorithm"], r.get("batch_runtime"), r.get("compile_time"))
        ] = r.get("batch_runtime") or 0.0
    wall = sum(batches.values())
    gpu = "GPU" if mach.get("gpu") else "no GPU"
    used = sorted({r.get("machine", {}).get("cores_used") for r in recs} - {None})
    if used == [1]:
        cores = " (1 core used by the runner)"
    elif len(used) == 1:
        cores = f" ({used[0]} cores used)"
    elif used:
        cores = f" ({' or '.join(map(str, used))} cores used by the runner; per run in its record)"
    else:
        cores = ""
    ver = r0.get("versions", {})
    gits = sorted({r.get("versions", {}).get("git", "?") for r in recs})
    git = gits[0] if len(gits) == 1 else f"{len(gits)} commits: " + ", ".join(gits)
    lines = [
        f"Budget {'/'.join(budgets)}: {'/'.join(map(str, ants))} ants × "
        f"{'/'.join(map(str, iters))} iterations, "
        f"{'/'.join(map(str, counts))} seeds per cell (seeds {seeds[0]}–{seeds[-1]}), {len(recs)} runs.",
        f"Machine: {mach.get('cpu', '?')}, {mach.get('cores', '?')}-core CPU{cores}"
        + f", JAX {ver.get('jax', '?')} on {mach.get('backend', '?')}, {gpu}.",
        f"Runs finished {dates[0][:16].replace('T', ' ')} – {dates[-1][:16].replace('T', ' ')} UTC; "
        f"solver wall time {wall / 60:.1f} min (sum over batches, compilation included).",
        f"sine_jax {ver.get('sine_jax', '?')} (git {git}; each run's own in its record), "
        f"numpy {ver.get('numpy', '?')}, scipy {ver.get('scipy', '?')}.",
    ]
    if manifest:
        sk = manifest.get("skipped_algorithms") or []
        if sk:
            lines.append(f"Configured but not registered when run (so missing here): {', '.join(sk)}.")
        # done = the records themselves (a killed runner leaves its manifest behind them)
        done = len({r["key"] for r in recs})
        if manifest.get("planned_runs") and done < manifest["planned_runs"]:
            lines.append(f"Incomplete: {done} of {manifest['planned_runs']} planned runs are done.")
    return lines


# ------------------------------------------------------------------------------ grouping
def _by(recs, *fields, metric: str):
    """``{(field values…): {seed: value}}``."""
    out: dict = defaultdict(dict)
    for r in recs:
        out[tuple(r[f] for f in fields)][r["seed"]] = float(r[metric])
    return out


def _instances(recs) -> list:
    n = {}
    for r in recs:
        n[r["instance"]] = (r["n_targets"], r["instance"])
    return sorted(n, key=lambda k: n[k])


def _single_setting(recs) -> list:
    """Keep one parameter setting (the first λ) per algorithm, for the comparison tables."""
    first: dict = {}
    out = []
    for r in recs:
        ps = json.dumps(r["parameters"], sort_keys=True)
        k = (r["instance"], r["robots"], r["algorithm"])
        first.setdefault(k, ps)
        if first[k] == ps:
            out.append(r)
    if len(out) < len(recs):
        warnings.warn(
            "report: several parameter settings per algorithm; the tables use the first", stacklevel=2
        )
    return out


# ------------------------------------------------------------------------------ tables kind
def tables_report(recs, header, rep: dict) -> tuple[list, list, dict]:
    """Comparison tables, Friedman tables and flagged paper cells. Returns
    ``(tables, markdown sections, {csv name: text})``."""
    recs = _single_setting(recs)
    scenario = rep.get("paper_scenario", "")
    pmap = rep.get("paper_instance", {})
    layout = rep.get("layout", "by_instance")
    algs = _order_algs(r["algorithm"] for r in recs)
    insts = _instances(recs)
    robots = sorted({r["robots"] for r in recs})
    tables: list = []
    flagged_used = set()
    for metric in ("total", "max"):
        smp = _by(recs, "instance", "robots", "algorithm", metric=metric)
        groups = (
            [(m, [(i, m) for i in insts]) for m in robots]
            if layout == "by_instance"
            else [(i, [(i, m) for m in robots]) for i in insts]
        )
        for g, cells in groups:
            labels, where = [], {}
            for inst, m in cells:
                if not any((inst, m, a) in smp for a in algs):
                    continue
                pid = paper.paper_id(pmap.get(inst, inst)) if layout == "by_instance" else ""
                lab = (f"{inst} ({pid})" if pid else inst) if layout == "by_instance" else f"{m}"
                labels.append(lab)
                where[lab] = (inst, m)
            if not labels:
                continue
            samples = {
                (lab, name(a)): smp[(*where[lab], a)]
                for lab in labels
                for a in algs
                if (*where[lab], a) in smp
            }
            what = "Total path length" if metric == "total" else "Maximum single-robot path length"
            title = f"{what} (mean ± std), " + (
                f"{g} robots" if layout == "by_instance" else f"{g}, by team size"
            )
            t = S.comparison_table(
                title,
                labels,
                [name(a) for a in algs],
                samples,
                row_header="Instance" if layout == "by_instance" else "Robots",
            )
            t.header = list(header)
            t.label = f"tab:{metric}-{g}"
            partial = False
            for row in t.rows[:-1]:
                inst, m = where[row[0].text]
                if any(c.mean is None for c in row[1:]):
                    row[0].text += " (incomplete)"
                    partial = True
                for a, c in zip(algs, row[1:]):
                    pv = paper.value(scenario, pmap.get(inst, inst), m, metric, a)
                    if pv is not None and c.mean is not None:
                        c.note = _fmt_paper(pv)
                        c.extra.update(paper_mean=pv[0], paper_std=pv[1])
                        if paper.is_inconsistent(scenario, pmap.get(inst, inst), m, a):
                            c.flag = "†"
                            c.extra["paper_inconsistent"] = 1
                            flagged_used.add((pmap.get(inst, inst), m, a))
            t.notes = [MARKER_NOTE]
            if partial:
                t.notes.append(
                    "(incomplete): the run stopped before every algorithm had this cell; "
                    "its markers compare only the algorithms present, "
                    "and the Friedman tables leave the cell out."
                )
            if any(c.note for row in t.rows for c in row):
                t.notes.append(
                    "Small print: the paper's mean ± std for the same cell. "
                    "† the paper's mean max and mean total of this cell "
                    "cannot both come from one set of runs (max < total/m or max > total)."
                )
            tables.append(t)
    fr_tables, fr_csv = friedman_tables(recs, algs, robots, header, scenario)
    tables += fr_tables
    md = [_inconsistent_section(scenario, flagged_used)]
    md.append(_runtime_section(recs, algs))
    return tables, md, {"friedman.csv": fr_csv}


def friedman_tables(recs, algs, robots, header, scenario) -> tuple[list, str]:
    """Friedman average ranks (blocks: instance cells) per team size and overall, plus the
    Holm-corrected post-hoc against the best-ranked algorithm."""
    out_tables = []
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "metric",
            "group",
            "algorithm",
            "avg_rank",
            "place",
            "n_blocks",
            "chi2",
            "p",
            "control",
            "z",
            "p_raw",
            "p_holm",
            "reject",
            "paper_avg_rank",
        ]
    )
    insts = _instances(recs)
    for metric in ("total", "max"):
        means: dict = {}
        for (i, m, a), v in _by(recs, "instance", "robots", "algorithm", metric=metric).items():
            means[(i, m, a)] = float(np.mean(list(v.values())))
        groups = [(f"{m} robots", m, [(i, m) for i in insts]) for m in robots]
        groups.append(("Overall", "all", [(i, m) for m in robots for i in insts]))
        results = []
        for gname, gkey, blocks in groups:
            mat = [[means.get((i, m, a), np.nan) for a in algs] for i, m in blocks]
            blocks_present = [row for row in mat if not all(np.isnan(row))]
            res = S.friedman(
                np.asarray(blocks_present, dtype=float).reshape(-1, len(algs)), [name(a) for a in algs]
            )
            S.friedman_posthoc(res)
            results.append((gname, gkey, res))
        cols = ["Algorithm"]
        show_paper = scenario == "tsplib"
        for gname, _, _ in results:
            cols += [f"{gname}: rank", "place"] + (["paper"] if show_paper else [])
        t = S.Table(
            f"Friedman average rank of the {'total' if metric == 'total' else 'maximum'} path length "
            "(lower is better)",
            cols,
        )
        t.header = list(header)
        t.label = f"tab:friedman-{metric}"
        overall = results[-1][2]
        order = np.argsort(overall.avg_ranks) if np.all(np.isfinite(overall.avg_ranks)) else range(len(algs))
        for j in order:
            row = [S.Cell(text=name(algs[j]))]
            for _g, gkey, res in results:
                ok = np.isfinite(res.avg_ranks[j])
                row.append(
                    S.Cell(text=f"{res.avg_ranks[j]:.2f}" if ok else "", bold=bool(ok and res.place[j] == 1))
                )
                row.append(S.Cell(text=str(int(res.place[j])) if ok else ""))
                if show_paper:
                    pv = paper.PAPER_FRIEDMAN[metric].get(name(algs[j]), {}).get(gkey)
                    row.append(S.Cell(text="" if pv is None else f"{pv:.2f}"))
            t.add_row(row)
        for gname, gkey, res in results:
            line = f"{gname}: N = {res.n_blocks} blocks" + (
                f" ({res.n_dropped} incomplete dropped)" if res.n_dropped else ""
            )
            if np.isfinite(res.statistic):
                line += f", Friedman χ² = {res.statistic:.2f}, p = {res.pvalue:.2g}"
            else:
                line += ", Friedman test needs ≥ 3 algorithms and ≥ 2 blocks"
            if res.posthoc:
                ph = "; ".join(
                    f"{p.b}: p_Holm = {p.p_holm:.2g}{' *' if p.reject else ''}" for p in res.posthoc
                )
                line += f". Post-hoc vs {res.posthoc[0].a} (Demšar rank z-test, Holm): {ph}"
            t.notes.append(line + ".")
            pmap = {(p.b): p for p in res.posthoc}
            for j, a in enumerate(algs):
                p = pmap.get(name(a))
                pv = paper.PAPER_FRIEDMAN[metric].get(name(a), {}).get(gkey) if show_paper else None
                w.writerow(
                    [
                        metric,
                        gname,
                        a,
                        _r(res.avg_ranks[j]),
                        int(res.place[j]) if np.isfinite(res.avg_ranks[j]) else "",
                        res.n_blocks,
                        _r(res.statistic),
                        _r(res.pvalue),
                        res.posthoc[0].a if res.posthoc else "",
                        _r(p.z) if p else "",
                        _r(p.p) if p else "",
                        _r(p.p_holm) if p else "",
                        int(p.reject) if p else "",
                        "" if pv is None else pv,
                    ]
                )
        t.notes.append(
            "* rejected at α = 0.05 after Holm's correction. "
            "Blocks are instance cells (mean over seeds); ties share ranks."
        )
        if show_paper:
            t.notes.append(
                "paper: the paper's Friedman score "
                "(its Tables friedman_ranking_combined / max_friedman_ranking_combined)."
            )
        out_tables.append(t)
    return out_tables, buf.getvalue()


def _r(x) -> str:
    return "" if x is None or not np.isfinite(x) else repr(float(x))


def _inconsistent_section(scenario: str, used: set) -> str:
    cells = [c for c in paper.inconsistent_cells() if c["scenario"] == scenario]
    if not cells:
        return ""
    lines = [
        f"### Paper cells that cannot come from one set of runs ({scenario})",
        "",
        f"{len(cells)} of the paper's {scenario} cells have mean max < mean total / m "
        "or mean max > mean total "
        "(impossible when both are averaged over the same runs; "
        f"{len(paper.inconsistent_cells())} such cells "
        "in the whole paper). They are marked † where our tables print them; "
        "we did not tune towards any paper value.",
        "",
        "| Instance | m | Algorithm | paper total | paper max | why |",
        "|---|---|---|---|---|---|",
    ]
    for c in cells:
        lines.append(
            f"| {c['instance']} | {c['robots']} | {c['algorithm']} "
            f"| {c['total']:.4g} | {c['max']:.4g} | {c['reason']} |"
        )
    return "\n".join(lines) + "\n"


def _runtime_section(recs, algs) -> str:
    lines = [
        "### Run time per algorithm",
        "",
        "| Algorithm | runs | mean s/run (amortised over its batch) | total s |",
        "|---|---|---|---|",
    ]
    for a in algs:
        rt = [r["runtime"] for r in recs if r["algorithm"] == a]
        lines.append(f"| {name(a)} | {len(rt)} | {np.mean(rt):.2f} | {np.sum(rt):.0f} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ ablation kind
def ablation_report(recs, header, rep: dict) -> tuple[list, list, dict]:
    """κ × team-size tables per instance and metric, markers vs the best κ of each column."""
    pn = rep.get("paper_n", {})
    pab = paper.ablation()
    tables = []
    for inst in _instances(recs):
        rs = [r for r in recs if r["instance"] == inst]
        kappas = sorted({float(r["parameters"].get("kappa", r["params_effective"].get("kappa"))) for r in rs})
        robots = sorted({r["robots"] for r in rs})
        for metric in ("total", "max"):
            smp: dict = defaultdict(dict)
            for r in rs:
                k = float(r["parameters"].get("kappa", r["params_effective"].get("kappa")))
                smp[(k, r["robots"])][r["seed"]] = float(r[metric])
            what = "Total path length" if metric == "total" else "Max single-robot path length"
            t = S.Table(f"{what} vs κ, {inst}", ["κ"] + [f"{m} robots" for m in robots])
            t.header = list(header)
            t.label = f"tab:ablation-{inst}-{metric}"
            cols = {}
            for m in robots:
                cols[m] = S.compare_to_best({k: smp[(k, m)] for k in kappas if (k, m) in smp})
            for k in kappas:
                row = [S.Cell(text=f"{k:g}")]
                for m in robots:
                    s = cols[m].get(k)
                    if s is None or s.n == 0:
                        row.append(S.Cell(text=""))
                        continue
                    c = S.Cell(s.mean, s.std, s.n, s.marker, s.best, extra={"p": s.p})
                    pv = pab.get((int(pn[inst]), m, metric, k)) if inst in pn else None
                    if pv is not None:
                        c.note = _fmt_paper(pv)
                        c.extra.update(paper_mean=pv[0], paper_std=pv[1])
                    row.append(c)
                t.add_row(row)
            t.notes = [
                MARKER_NOTE.replace("of its row", "of its column (over κ)").replace(
                    "The bottom row counts ▲/▼/◆.", ""
                )
            ]
            if inst in pn:
                t.notes.append(
                    f"Small print: the paper's value for its {pn[inst]}-city instance "
                    "(a different, unnamed instance)."
                )
            tables.append(t)
    return tables, [], {}


# ------------------------------------------------------------------------------ pareto kind
class _Pt:
    __slots__ = ("lam", "max", "seed", "total")

    def __init__(self, lam, seed, total, mx):
        self.lam, self.seed, self.total, self.max = lam, seed, total, mx


def _non_dominated(points):
    try:
        from sine_jax.pareto import non_dominated
    except ImportError:  # pragma: no cover - older checkouts
        pts = sorted(points, key=lambda p: (p.total, p.max))
        out, best = [], math.inf
        for p in pts:
            if p.max < best:
                out.append(p)
                best = p.max
        return out
    return non_dominated(points)


def pareto_report(recs, header, rep: dict) -> tuple[list, list, dict, dict]:
    """Per-λ mean tables and non-dominated sets. Returns tables, md, csvs and the fronts."""
    algs = _order_algs(r["algorithm"] for r in recs)
    tables, fronts = [], {}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["instance", "robots", "algorithm", "lam", "seed", "total", "max", "on_front"])
    for inst in _instances(recs):
        for m in sorted({r["robots"] for r in recs if r["instance"] == inst}):
            rs = [r for r in recs if r["instance"] == inst and r["robots"] == m]
            lams = sorted({float(r["lam"]) for r in rs})
            t = S.Table(f"{inst}, {m} robots: mean total / mean max per λ", ["λ"] + [name(a) for a in algs])
            t.header = list(header)
            t.label = f"tab:pareto-{inst}-{m}"
            for lam in lams:
                row = [S.Cell(text=f"{lam:g}")]
                for a in algs:
                    sel = [r for r in rs if r["algorithm"] == a and abs(r["lam"] - lam) < 1e-9]
                    if not sel:
                        row.append(S.Cell(text=""))
                        continue
                    tot = np.mean([r["total"] for r in sel])
                    mx = np.mean([r["max"] for r in sel])
                    row.append(
                        S.Cell(
                            text=(
                                f"{S.fmt_mean_std(tot, None, 'plain')} / {S.fmt_mean_std(mx, None, 'plain')}"
                            ),
                            extra={"total": tot, "max": mx, "n": len(sel)},
                        )
                    )
                t.add_row(row)
            summary = []
            for a in algs:
                pts = [_Pt(r["lam"], r["seed"], r["total"], r["max"]) for r in rs if r["algorithm"] == a]
                if not pts:
                    continue
                fr = _non_dominated(pts)
                fronts[(inst, m, a)] = (pts, fr)
                on = {id(p) for p in fr}
                for p in pts:
                    w.writerow([inst, m, a, p.lam, p.seed, repr(p.total), repr(p.max), int(id(p) in on)])
                summary.append(
                    f"{name(a)}: {len(fr)} non-dominated of {len(pts)} runs — "
                    + ", ".join(f"(λ={p.lam:g}, s{p.seed}: {p.total:.4g}, {p.max:.4g})" for p in fr)
                )
            t.notes = ["Non-dominated (total, max) runs over all λ and seeds:", *summary]
            tables.append(t)
    return tables, [], {"front.csv": buf.getvalue()}, fronts


# ------------------------------------------------------------------------------ routes kind
def routes_report(recs, header, rep: dict) -> tuple[list, list, dict]:
    """A total/max table of every algorithm (markers vs the best algorithm per column)."""
    recs = _single_setting(recs)
    algs = _order_algs(r["algorithm"] for r in recs)
    tables = []
    for inst in _instances(recs):
        for m in sorted({r["robots"] for r in recs if r["instance"] == inst}):
            rs = [r for r in recs if r["instance"] == inst and r["robots"] == m]
            t = S.Table(f"{inst}, {m} robots: every algorithm", ["Algorithm", "total", "max"])
            t.header = list(header)
            cols = {}
            for metric in ("total", "max"):
                cols[metric] = S.compare_to_best(
                    {a: {r["seed"]: r[metric] for r in rs if r["algorithm"] == a} for a in algs}
                )
            for a in algs:
                row = [S.Cell(text=name(a))]
                for metric in ("total", "max"):
                    s = cols[metric][a]
                    row.append(S.Cell(s.mean, s.std, s.n, s.marker, s.best, extra={"p": s.p}))
                t.add_row(row)
            t.notes = [
                MARKER_NOTE.replace("of its row", "of its column").replace("The bottom row counts ▲/▼/◆.", "")
            ]
            tables.append(t)
    return tables, [], {}


# ------------------------------------------------------------------------------ terrain
def _is_terrain(r) -> bool:
    spec = r.get("instance_spec") or {}
    return bool(spec.get("terrain")) and spec.get("distances", "terrain") == "terrain"


def _means(recs, inst, m, alg) -> tuple[float, float, int]:
    rs = [r for r in recs if r["instance"] == inst and r["robots"] == m and r["algorithm"] == alg]
    if not rs:
        return math.nan, math.nan, 0
    return float(np.mean([r["total"] for r in rs])), float(np.mean([r["max"] for r in rs])), len(rs)


def _km(x: float, div: float) -> str:
    return "" if not np.isfinite(x) else f"{x / div:.1f}"


def _ratio(a: float, b: float) -> str:
    return "" if not (np.isfinite(a) and np.isfinite(b) and b > 0) else f"{a / b:.3f}"


def _straight_length(r, control_recs) -> float:
    """Total length of a terrain run's routes measured in straight lines (haversine) on the same
    points: the control instance's problem (same nodes, same starts)."""
    import sine_jax as sj

    c = next(x for x in control_recs if x["robots"] == r["robots"])
    return float(sj.evaluate(_problem(c), [np.asarray(x) for x in r["routes"]]).total)


def terrain_tables(recs, header, rep: dict, d: Path) -> tuple[list, list]:
    """Straight-line vs terrain: per team size, the means of the terrain instances beside their
    straight-line control on the same points (``report.control``) and beside the straight-line
    study's instances (``report.straight_instance`` in ``report.straight_study``, a results
    folder relative to this one: other points)."""
    recs = _single_setting(recs)
    algs = _order_algs(r["algorithm"] for r in recs)
    lead = "sine+" if "sine+" in algs else algs[0]
    tables: list = []
    md: list = []
    div = 1000.0  # metres -> km: the Antarctica studies are lat/lon
    for ter, ctl in (rep.get("control") or {}).items():
        crecs = [r for r in recs if r["instance"] == ctl]
        trecs = [r for r in recs if r["instance"] == ter]
        if not crecs or not trecs:
            continue
        robots = sorted({r["robots"] for r in trecs} & {r["robots"] for r in crecs})
        t = S.Table(
            f"Straight line vs terrain on the same points: {ter} vs {ctl}, {name(lead)} "
            "(mean over seeds, km)",
            [
                "Robots",
                "straight total",
                "terrain total",
                "terrain / straight",
                "terrain routes, straight length",
                "straight max",
                "terrain max",
                "terrain / straight (max)",
            ],
        )
        t.header = list(header)
        t.label = f"tab:terrain-vs-straight-{ter}"
        for m in robots:
            ct, cm, _ = _means(recs, ctl, m, lead)
            tt, tm, _ = _means(recs, ter, m, lead)
            runs = [r for r in trecs if r["robots"] == m and r["algorithm"] == lead]
            rs = float(np.mean([_straight_length(r, crecs) for r in runs])) if runs else math.nan
            t.add_row(
                [
                    S.Cell(text=str(m)),
                    S.Cell(text=_km(ct, div), extra={"value": ct}),
                    S.Cell(text=_km(tt, div), extra={"value": tt}),
                    S.Cell(text=_ratio(tt, ct)),
                    S.Cell(text=_km(rs, div), extra={"value": rs}),
                    S.Cell(text=_km(cm, div), extra={"value": cm}),
                    S.Cell(text=_km(tm, div), extra={"value": tm}),
                    S.Cell(text=_ratio(tm, cm)),
                ]
            )
        t.notes = [
            f"{ctl} has exactly the targets and starts of {ter} with haversine (straight-line) "
            f"distances; {ter} measures every leg along its shortest path over the 1 km land cells. "
            "'terrain routes, straight length': the terrain runs' own routes measured in straight "
            "lines, so terrain total / this is the detour of the paths alone."
        ]
        tables.append(t)
        r2 = S.Table(
            f"Terrain / straight-line ratio of the mean total and mean max, {ter} vs {ctl}, every algorithm",
            ["Robots"] + [name(a) for a in algs],
        )
        r2.header = list(header)
        r2.label = f"tab:terrain-ratio-{ter}"
        for m in robots:
            row = [S.Cell(text=str(m))]
            for a in algs:
                ct, cm, _ = _means(recs, ctl, m, a)
                tt, tm, _ = _means(recs, ter, m, a)
                row.append(S.Cell(text=f"{_ratio(tt, ct)} / {_ratio(tm, cm)}"))
            r2.add_row(row)
        r2.notes = [
            "total / max: mean over the seeds on the terrain divided by the same on the straight lines."
        ]
        tables.append(r2)
    si = rep.get("straight_instance") or {}
    other = d / rep["straight_study"] if rep.get("straight_study") else None
    if si and other is not None:
        try:
            srecs = _single_setting(read_records(other))
        except (OSError, ValueError):
            srecs = []
        if not srecs:
            md.append(f"(The straight-line study {other} has no results here; its comparison is left out.)\n")
        else:
            t = S.Table(
                f"The terrain study beside the straight-line study ({other.parent.name}/{other.name}), "
                f"{name(lead)} (mean over seeds, km)",
                [
                    "Instance",
                    "Robots",
                    "straight study total",
                    "terrain total",
                    "ratio",
                    "straight study max",
                    "terrain max",
                    "ratio (max)",
                ],
            )
            t.header = list(header)
            t.label = "tab:terrain-vs-straight-study"
            for ter, st in si.items():
                for m in sorted({r["robots"] for r in recs if r["instance"] == ter}):
                    ct, cm, n_s = _means(srecs, st, m, lead)
                    tt, tm, _ = _means(recs, ter, m, lead)
                    if not n_s:
                        continue
                    t.add_row(
                        [
                            S.Cell(text=f"{ter} / {st}"),
                            S.Cell(text=str(m)),
                            S.Cell(text=_km(ct, div), extra={"value": ct}),
                            S.Cell(text=_km(tt, div), extra={"value": tt}),
                            S.Cell(text=_ratio(tt, ct)),
                            S.Cell(text=_km(cm, div), extra={"value": cm}),
                            S.Cell(text=_km(tm, div), extra={"value": tm}),
                            S.Cell(text=_ratio(tm, cm)),
                        ]
                    )
            t.notes = [
                "Not the same points: the straight-line study's targets and starts include some on "
                "Inexpressible Island (its second start among them), which ground robots on the "
                "mainland cannot reach; the terrain instances keep to the mainland (the same sampler, "
                "so most targets coincide, and starts chosen the same way among mainland coastal "
                "points). The control table above compares like with like."
            ]
            tables.append(t)
    return tables, md


def land_check_section(recs, instances) -> str:
    """The land check (:func:`experiments.antarctica.land_check`) over the routes the maps draw
    (each algorithm's lowest seed), per map instance and team size, and over every run."""
    from .antarctica import land_check

    recs = _single_setting(recs)
    keys = (
        "paths",
        "vertices",
        "vertices_on_land",
        "stops_in_closed_cells",
        "centres_off_cells",
        "segment_points",
        "segment_points_on_land",
    )

    def add(tot, c):
        for k in keys:
            if c[k] is not None:
                tot[k] = tot.get(k, 0) + c[k]

    lines = [
        "### Do the drawn routes stay on land?",
        "",
        "Every vertex of every robot's path as the maps draw it (`sine_jax.plotting.route_path`: "
        "the stops and, on a terrain instance, the centres of the cells each leg passes) tested "
        "with `global_land_mask.globe.is_land`; on a terrain instance also every vertex that is not "
        "a stop against the 1 km raster's land cells; and 9 points inside every segment of the "
        "path (straight in lat/lon) with the mask (`experiments/antarctica.py: land_check`).",
        "",
        "| Routes | Robots | paths | vertices | vertices on land | stops in sea cells of the raster "
        "| cell centres off land cells | segment points on land |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for mi in instances:
        geo = [r for r in recs if r["instance"] == mi]
        for m in sorted({r["robots"] for r in geo}):
            sel = [r for r in geo if r["robots"] == m]
            problem = _problem(sel[0])
            tot: dict = {}
            algs = list(dict.fromkeys(r["algorithm"] for r in sel))
            for a in algs:
                r = min((r for r in sel if r["algorithm"] == a), key=lambda r: r["seed"])
                add(tot, land_check(problem, r["routes"]))
            lines.append(_land_row(f"{mi} maps ({len(algs)} panels)", str(m), tot))
    # every run of the mapped instances and of every terrain instance
    every = list(dict.fromkeys([*instances, *(r["instance"] for r in recs if _is_terrain(r))]))
    for mi in every:
        geo = [r for r in recs if r["instance"] == mi]
        tot = {}
        for m in sorted({r["robots"] for r in geo}):
            sel = [r for r in geo if r["robots"] == m]
            problem = _problem(sel[0])
            for r in sel:
                add(tot, land_check(problem, r["routes"]))
        if geo:
            lines.append(_land_row(f"{mi}: all {len(geo)} runs", "all", tot))
    lines += [
        "",
        "Stops in sea cells of the raster are starts snapped onto the land (`meta['snapped']` of the "
        "instance: the join from the exact coastal point to its land cell's centre); segment points "
        "off land on a terrain instance lie on those joins or where a segment between two land cell "
        "centres crosses a sea pixel of the mask finer than the raster's cells.",
    ]
    return "\n".join(lines) + "\n"


def _land_row(label: str, m: str, tot: dict) -> str:
    def n(k):
        return "—" if k not in tot else str(tot[k])

    seg, on = tot.get("segment_points", 0), tot.get("segment_points_on_land", 0)
    share = f"{on} of {seg} ({100 * on / max(seg, 1):.2f} %)"
    return (
        f"| {label} | {m} | {n('paths')} | {n('vertices')} | {n('vertices_on_land')} | "
        f"{n('stops_in_closed_cells')} | {n('centres_off_cells')} | {share} |"
    )


# ------------------------------------------------------------------------------ figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def rank_figure(friedman_csv: str, path: Path, title: str) -> Path:
    """Friedman average ranks as grouped bars (one group per team size and overall, one bar per
    algorithm), total and max side by side; the paper's ranks, where it gives them, as diamonds
    (bar colour, black edge) at the bars' positions."""
    plt = _plt()
    rows = list(csv.DictReader(io.StringIO(friedman_csv)))
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), squeeze=False)
    for ax, metric in zip(axes[0], ("total", "max")):
        rs = [r for r in rows if r["metric"] == metric]
        groups = list(dict.fromkeys(r["group"] for r in rs))
        algs = list(dict.fromkeys(r["algorithm"] for r in rs))
        w = 0.8 / max(len(algs), 1)
        for j, a in enumerate(algs):
            xs, ys, px, py = [], [], [], []
            for g_i, g in enumerate(groups):
                hit = [r for r in rs if r["group"] == g and r["algorithm"] == a]
                if not hit or hit[0]["avg_rank"] in ("", "nan"):
                    continue
                x = g_i - 0.4 + w * (j + 0.5)
                xs.append(x)
                ys.append(float(hit[0]["avg_rank"]))
                if hit[0].get("paper_avg_rank") not in (None, "", "nan"):
                    px.append(x)
                    py.append(float(hit[0]["paper_avg_rank"]))
            col = plt.get_cmap("tab20")(j % 20)  # distinct colours for up to 20 algorithms
            ax.bar(xs, ys, width=w, label=a, color=col)
            if px:
                ax.plot(px, py, "D", mfc=col, mec="black", ms=5, mew=1.0, ls="none")
        ax.set_xticks(range(len(groups)))
        ax.set_xticklabels(groups)
        ax.set_ylabel("Friedman average rank (lower is better)")
        ax.set_title(f"{'total' if metric == 'total' else 'maximum'} path length")
    h, lab = axes[0, 0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=max(len(lab), 1), fontsize=8, frameon=False)
    fig.suptitle(title + " — bars: ours; ◆ (black edge): the paper's rank where it gives one", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _problem(r):
    return build_problem(r["instance_spec"], r["robots"], r["mode"], r["bounds"], r.get("rounding", "exact"))


def _draw_routes(problem, routes, ax, title):
    try:
        from sine_jax.plotting import plot_routes
    except ImportError:  # pragma: no cover - checkouts without sine_jax.plotting
        from sine_jax.problem.instance import is_latlon, latlon_degrees

        xy = np.asarray(problem.instance.coords)
        if is_latlon(problem.instance):
            xy = latlon_degrees(problem.instance)[:, ::-1]
        for r in routes:
            r = np.asarray(r, dtype=int)
            dep = [] if problem.robot_depots is None else [int(problem.robot_depots[len(ax.lines)])]
            cyc = np.concatenate([dep, r, dep or r[:1]]).astype(int)
            ax.plot(xy[cyc, 0], xy[cyc, 1], "-o", ms=2, lw=1)
        ax.set_title(title, fontsize="small")
        return
    plot_routes(problem, routes, ax=ax, title=title, legend=False, s=6, lw=1.0)
    ax.title.set_fontsize("small")


def route_panels(recs, path: Path, title: str, background: bool = False) -> Path:
    """One panel per algorithm (its lowest seed) for the records of one instance and team."""
    plt = _plt()
    algs = list(dict.fromkeys(r["algorithm"] for r in recs))  # run order = the config's order
    n = len(algs)
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 4.2 * nrow), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    problem = _problem(recs[0])
    bbox = None
    if background:
        try:
            from sine_jax.plotting import latlon_bbox

            bbox = latlon_bbox(problem, pad=0.08)
        except (ImportError, ValueError):
            bbox = None
    for ax, a in zip(axes.ravel(), algs):
        r = min((r for r in recs if r["algorithm"] == a), key=lambda r: r["seed"])
        if bbox is not None:
            from sine_jax.plotting import plot_map_background

            plot_map_background(ax, bbox, resolution=250)
        unit_name, unit = length_unit(problem.instance)  # km for haversine and lat/lon terrains
        u = f" {unit_name}" if unit_name else ""
        _draw_routes(
            problem,
            [np.asarray(x) for x in r["routes"]],
            ax,
            f"{name(a)}: total {r['total'] / unit:.4g}{u}, max {r['max'] / unit:.4g}{u} (seed {r['seed']})",
        )
    fig.suptitle(title, fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def ablation_figure(recs, path: Path, rep: dict) -> Path:
    plt = _plt()
    pn = rep.get("paper_n", {})
    pab = paper.ablation()
    insts = _instances(recs)
    fig, axes = plt.subplots(len(insts), 2, figsize=(10, 3.2 * len(insts)), squeeze=False)
    for i, inst in enumerate(insts):
        rs = [r for r in recs if r["instance"] == inst]
        for j, metric in enumerate(("total", "max")):
            ax = axes[i, j]
            for m in sorted({r["robots"] for r in rs}):
                ks = sorted({float(r["parameters"]["kappa"]) for r in rs if r["robots"] == m})
                mu = [
                    np.mean(
                        [r[metric] for r in rs if r["robots"] == m and float(r["parameters"]["kappa"]) == k]
                    )
                    for k in ks
                ]
                sd = [
                    np.std(
                        [r[metric] for r in rs if r["robots"] == m and float(r["parameters"]["kappa"]) == k]
                    )
                    for k in ks
                ]
                line = ax.errorbar(ks, mu, yerr=sd, marker="o", ms=3, capsize=2, label=f"{m} robots")
                if inst in pn:
                    pv = [pab.get((int(pn[inst]), m, metric, k)) for k in ks]
                    if all(v is not None for v in pv):
                        ax.plot(ks, [v[0] for v in pv], "--", color=line[0].get_color(), alpha=0.6, lw=1)
            ax.set_xscale("symlog", linthresh=0.1)
            ax.set_xlabel("κ")
            ax.set_title(f"{inst}: {metric}" + (" (dashed: paper)" if inst in pn else ""), fontsize="small")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def pareto_figure(fronts: dict, path: Path) -> Path:
    plt = _plt()
    insts = list(dict.fromkeys(k[0] for k in fronts))
    robots = sorted({k[1] for k in fronts})
    fig, axes = plt.subplots(
        len(insts), len(robots), figsize=(4.2 * len(robots), 3.6 * len(insts)), squeeze=False
    )
    all_algs = _order_algs(k[2] for k in fronts)
    colour = {a: plt.get_cmap("tab10")(i % 10) for i, a in enumerate(all_algs)}
    for i, inst in enumerate(insts):
        for j, m in enumerate(robots):
            ax = axes[i, j]
            for a in _order_algs(k[2] for k in fronts if k[0] == inst and k[1] == m):
                pts, fr = fronts[(inst, m, a)]
                ax.scatter([p.total for p in pts], [p.max for p in pts], s=8, alpha=0.35, color=colour[a])
                ax.plot(
                    [p.total for p in fr],
                    [p.max for p in fr],
                    "o-",
                    ms=4,
                    color=colour[a],
                    label=f"{name(a)} ({len(fr)})",
                )
            ax.set_title(f"{inst}, {m} robots", fontsize="small")
            ax.set_xlabel("total Σ L_k")
            ax.set_ylabel("max L_k")
            ax.grid(True, alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize="x-small")
            else:
                ax.text(0.5, 0.5, "not run", ha="center", va="center", transform=ax.transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------ driver
def report(directory, figures: bool = True) -> list[Path]:
    """Write the report of ``directory``'s ``results.jsonl``; returns the files written."""
    d = Path(directory)
    recs = read_records(d)
    if not recs:
        raise ValueError(f"report: no results in {d}")
    manifest = read_manifest(d) or None  # a corrupt one: a warning, then none
    kind = recs[0].get("kind", "tables")
    rep = recs[0].get("report", {}) or {}
    header = header_lines(recs, manifest)
    title = recs[0].get("title", recs[0].get("study", ""))
    written: list[Path] = []
    md_extra: list = []
    csvs: dict = {}
    figs: list = []
    if kind == "tables":
        tables, md_extra, csvs = tables_report(recs, header, rep)
        mis = rep.get("map_instance") or []
        mis = [mis] if isinstance(mis, str) else list(mis)
        if figures and csvs.get("friedman.csv"):
            figs.append(rank_figure(csvs["friedman.csv"], d / "friedman.png", f"{title}: Friedman ranks"))
        if figures:
            for mi in mis:
                geo = [r for r in _single_setting(recs) if r["instance"] == mi]
                for m in sorted({r["robots"] for r in geo}):
                    sel = [r for r in geo if r["robots"] == m]
                    figs.append(
                        route_panels(
                            sel,
                            d / f"routes_{mi}_m{m}.png",
                            f"{mi}, {m} robots (seed {min(r['seed'] for r in sel)})"
                            + (": routes along their land paths" if _is_terrain(sel[0]) else ""),
                            background=True,
                        )
                    )
        if rep.get("control") or rep.get("straight_instance"):
            t_extra, md_terrain = terrain_tables(recs, header, rep, d)
            tables = t_extra + tables  # the headline first
            md_extra = md_terrain + md_extra
        if rep.get("land_check"):
            md_extra = [land_check_section(recs, mis), *md_extra]
    elif kind == "ablation":
        tables, md_extra, csvs = ablation_report(recs, header, rep)
        if figures:
            figs.append(ablation_figure(recs, d / "ablation.png", rep))
    elif kind == "pareto":
        tables, md_extra, csvs, fronts = pareto_report(recs, header, rep)
        if figures and fronts:
            figs.append(pareto_figure(fronts, d / "pareto.png"))
    elif kind == "routes":
        tables, md_extra, csvs = routes_report(recs, header, rep)
        if figures:
            for inst in _instances(recs):
                for m in sorted({r["robots"] for r in recs if r["instance"] == inst}):
                    sel = [r for r in _single_setting(recs) if r["instance"] == inst and r["robots"] == m]
                    figs.append(
                        route_panels(
                            sel, d / f"routes_{inst}_m{m}.png", f"{inst}, {m} robots: one panel per algorithm"
                        )
                    )
    else:
        raise ValueError(f"report: unknown kind {kind!r}")
    md = [f"# {title}", ""]
    if manifest and manifest.get("config"):
        md += [
            f"Config: `{Path(manifest['config']).name}` (copy: `config.toml`); "
            f"results: `results.jsonl` ({len(recs)} runs).",
            "",
        ]
    for f in figs:
        md += [f"![{f.stem}]({f.name})", ""]
    for t in tables:
        md.append(t.to_markdown())
    md += [s for s in md_extra if s]
    (d / "report.md").write_text("\n".join(md) + "\n")
    written.append(d / "report.md")
    tex = ["% generated by python -m experiments report; needs amssymb, booktabs, graphicx", ""]
    tex += [t.to_latex() for t in tables]
    (d / "report.tex").write_text("\n".join(tex))
    written.append(d / "report.tex")
    (d / "cells.csv").write_text(S.tables_to_csv(tables))
    written.append(d / "cells.csv")
    for nm, text in csvs.items():
        (d / nm).write_text(text)
        written.append(d / nm)
    return written + figs
