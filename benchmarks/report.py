"""Regenerate the benchmark tables from the stored records: ``benchmarks/RESULTS.md``, and for
the documentation site ``docs/benchmarks/tables.md`` (the same tables) and
``docs/benchmarks/summary.md`` (one summary table, included by the benchmarks page).

    python benchmarks/report.py            # or: make results
    python benchmarks/report.py --check    # exit 1 when a generated file is out of date

Every panel is rendered by its benchmark's own ``table`` / ``report`` code (imported, not
copied): the held-out and development panels against live peers by
:func:`benchmarks.peers.table` (first: the held-out figures are the headline), the earlier
min-sum and min-max peer stores by :func:`benchmarks._peers_published.table`, the baselines by
:func:`benchmarks.baselines_bench.report`, the ``sj.front`` panel (when its store exists) by
``benchmarks/front.py table``. Each panel names its store, how many records it holds and the
commits (and machines, where recorded) its records carry. The output depends on the stores
alone (and on the paper's table, ``$SINE_JAX_PAPER_RESULTS``, for the baselines' references),
so regenerating unchanged stores changes nothing. The narrative of each benchmark — commands,
machines, dates, readings — is ``docs/benchmarks/notes.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import gzip
import io
import json
import shutil
import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BENCH = ROOT / "benchmarks"
DOCS = ROOT / "docs" / "benchmarks"
sys.path.insert(0, str(ROOT))

RESULTS = BENCH / "RESULTS.md"
TABLES = DOCS / "tables.md"
SUMMARY = DOCS / "summary.md"
#: figures the panels' scripts draw beside their stores, copied into the site
FIGURES = ("peers_minsum.png", "peers_minsum_120.png", "peers_minmax.png", "front_pr1002.png")


@dataclass
class Panel:
    title: str
    anchor: str  # the section of docs/benchmarks/notes.md that tells its story
    store: Path
    render: Callable[[Path], str]  # the panel's markdown (its script's own table output)
    headline: Callable[[str], str]  # one line for the summary table, from the rendered text
    records: Callable[[Path], list[dict]]  # the stored records (commits, machines)
    figure: str | None = None


def _captured(fn: Callable[[], object]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        fn()
    return out.getvalue().strip("\n")


def _jsonl(path: Path) -> list[dict]:
    opener = gzip.open if path.suffix == ".gz" else open
    rows = []
    with opener(path, "rt") as f:
        for line in f:
            try:
                rows.append(json.loads(line))
            except ValueError:
                continue  # a torn last line of an interrupted run
    return rows


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _line(text: str, *starts: str) -> str:
    for line in text.splitlines():
        if line.startswith(starts):
            return line.strip()
    return ""


# ------------------------------------------------------------------------------ panels
def _live(split: str) -> Callable[[Path], str]:
    def render(store: Path) -> str:
        from benchmarks import peers

        args = argparse.Namespace(time=None, store=str(store), panel=split)
        return _captured(lambda: peers.table(args))

    return render


def _live_headline(split: str) -> Callable[[str], str]:
    return lambda text: "; ".join(
        line[2:].strip() for line in text.splitlines() if line.startswith(f"- {split} ")
    )


def _live_records(split: str) -> Callable[[Path], list[dict]]:
    return lambda store: [r for r in _jsonl(store) if r.get("split") == split]


def _peers(part: str, time: float) -> Callable[[Path], str]:
    def render(store: Path) -> str:
        from benchmarks import _peers_published, peers

        args = argparse.Namespace(time=time, store=str(store), figure=None)
        return _captured(
            lambda: _peers_published.table(args, part, store, peers.MINSUM_CELLS, peers.LKH3_MINMAX)
        )

    return render


def _peers_records(time: float) -> Callable[[Path], list[dict]]:
    return lambda store: [r for r in _jsonl(store) if r.get("time") == time]


def _baselines(store: Path) -> str:
    sys.path.insert(0, str(BENCH))
    import baselines_bench

    args = argparse.Namespace(csv=str(store), iters=None, seeds=None)
    return _captured(lambda: baselines_bench.report(args))


def _baselines_headline(text: str) -> str:
    total = _line(text, "- total (")
    return total[2:] if total else _line(text, "total: ours")


def _front_csv(store: Path) -> str:
    rows = _csv(store)
    out = ["| λ | total | max | on front |", "|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['lam']} | {r['total']} | {r['max']} | {'yes' if r['on_front'] == '1' else 'no'} |")
    on = [r for r in rows if r["on_front"] == "1"]
    tot = [float(r["total"]) for r in on]
    mx = [float(r["max"]) for r in on]
    out.append(
        f"\n{len(on)} of {len(rows)} λ on the front; total {min(tot):.6g} … {max(tot):.6g}, "
        f"max {min(mx):.6g} … {max(mx):.6g}"
    )
    return "\n".join(out)


def _front_bench(store: Path) -> str:
    from benchmarks import front

    return _captured(lambda: front.main(["table", "--store", str(store)]))


def _payload_bench(store: Path) -> str:
    from benchmarks import payload

    return _captured(lambda: payload.main(["table", "--store", str(store)]))


def _prize_bench(store: Path) -> str:
    from benchmarks import payload

    return _captured(lambda: payload.main(["table", "--prizes", "--store", str(store)]))


PANELS = [
    Panel(
        "Held-out cells: sine+ vs live LKH-3, HGS-CVRP and PyVRP ILS, same wall time",
        "live-peers-held-out-and-development-panels",
        BENCH / "peers.jsonl.gz",
        _live("held-out"),
        _live_headline("held-out"),
        _live_records("held-out"),
    ),
    Panel(
        "Development cells: sine+ vs live LKH-3, HGS-CVRP and PyVRP ILS, same wall time",
        "live-peers-held-out-and-development-panels",
        BENCH / "peers.jsonl.gz",
        _live("dev"),
        _live_headline("dev"),
        _live_records("dev"),
    ),
    Panel(
        "Min-sum with depots: sine+ vs PyVRP, 30 s",
        "min-sum-with-depots-sine-vs-pyvrp-hgs-same-wall-time",
        BENCH / "peers_minsum.jsonl",
        _peers("minsum", 30.0),
        lambda t: _line(t, "geometric mean"),
        _peers_records(30.0),
        "peers_minsum.png",
    ),
    Panel(
        "Min-sum with depots: sine+ vs PyVRP, 120 s",
        "at-120-s-seed-0-all-16-cells",
        BENCH / "peers_minsum.jsonl",
        _peers("minsum", 120.0),
        lambda t: _line(t, "geometric mean"),
        _peers_records(120.0),
        "peers_minsum_120.png",
    ),
    Panel(
        "Min-max against LKH-3's published values, 120 s",
        "min-max-against-lkh-3s-published-values-defaults-120-s",
        BENCH / "peers_minmax.jsonl",
        _peers("minmax", 120.0),
        lambda t: _line(t, "mean gap"),
        _peers_records(120.0),
        "peers_minmax.png",
    ),
    Panel(
        "Baselines against the paper (200 iterations, 3 seeds)",
        "baselines",
        BENCH / "baselines_results.csv",
        _baselines,
        _baselines_headline,
        _csv,
    ),
    Panel(
        "sine+ λ-front on pr1002 with 4 robots",
        "sine-λ-front-on-pr1002-with-4-robots",
        BENCH / "front_pr1002.csv",
        _front_csv,
        lambda t: t.splitlines()[-1].strip(),
        _csv,
        "front_pr1002.png",
    ),
    Panel(
        "Payloads: sine+ vs PyVRP ILS on capacitated VRPs, 20 s",
        "payloads-sine-vs-pyvrp-ils-on-capacitated-vrps",
        BENCH / "payload.jsonl.gz",
        _payload_bench,
        lambda t: _line(t, "geometric mean"),
        lambda p: [r for r in _jsonl(p) if not r.get("prizes")],
    ),
    Panel(
        "Prize collecting: sine+ vs PyVRP ILS, optional customers, 20 s",
        "prize-collecting-the-same-cells-with-every-customer-optional",
        BENCH / "payload.jsonl.gz",
        _prize_bench,
        lambda t: _line(t, "geometric mean"),
        lambda p: [r for r in _jsonl(p) if r.get("prizes")],
    ),
    Panel(
        "sj.front against a live peer front",
        "",
        BENCH / "front.jsonl.gz",
        _front_bench,
        lambda t: _line(t, "held-out:") or _line(t, "all:") or t.splitlines()[-1].strip(),
        _jsonl,
    ),
]


def _stamps(records: list[dict], key: str) -> str:
    counts = Counter(str(r[key]) for r in records if r.get(key))
    if not counts:
        return "not in the records"
    return ", ".join(f"{k} ({n})" for k, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


# ------------------------------------------------------------------------------ output
def build() -> dict[Path, str]:
    """The generated files' text, by path."""
    stores = sorted({p.store for p in PANELS if p.store.is_file()})
    names = ", ".join(f"`{s.relative_to(ROOT)}`" for s in stores)
    note = f"generated by benchmarks/report.py from {names}; do not edit (`make results` regenerates it)"
    summary = ["| panel | store | records | result | commits of the records |", "|---|---|---|---|---|"]
    sections: list[tuple[Panel, str, list[dict]]] = []
    for p in PANELS:
        if not p.store.is_file():
            continue
        recs = p.records(p.store)
        text = p.render(p.store)
        sections.append((p, text, recs))
        summary.append(
            f"| {p.title} | `{p.store.name}` | {len(recs)} | {p.headline(text) or '–'} | "
            f"{_stamps(recs, 'commit')} |"
        )
    summary_md = "\n".join(summary)

    def page(notes: str, figures: str, head: str) -> str:
        out = [head, "", f"*{note}.*", ""]
        out += [
            "Each panel's table is printed by its benchmark script's own table code from the store "
            f"named; the command, machine, date and budget of every measurement and what the figures "
            f"say are in [the notes]({notes}). The records carry their commit (`+dirty`: uncommitted "
            "work in the tree) where the script stored one, and no machine: every store here was "
            "written on the shared 2-core x86_64 CPU the notes name.",
            "",
            "## Summary",
            "",
            summary_md,
        ]
        for p, text, recs in sections:
            out += ["", f"## {p.title}", ""]
            link = f"{notes}#{p.anchor}" if p.anchor else notes
            machines = _stamps(recs, "machine")
            out.append(
                f"Store `benchmarks/{p.store.name}`, {len(recs)} records; commits: "
                f"{_stamps(recs, 'commit')}; machines: {machines}. Notes: [{p.title}]({link})."
            )
            out += ["", text]
            if p.figure and (BENCH / p.figure).is_file():
                out += ["", f"![{p.title}]({figures}{p.figure})"]
        return "\n".join(out) + "\n"

    summary_file = (
        f"<!-- {note} -->\n\n" + summary_md + "\n\nEvery panel's table: [Tables](tables.md); "
        "the story of each: [Notes](notes.md).\n"
    )
    return {
        RESULTS: page("../docs/benchmarks/notes.md", "", "# Benchmark results"),
        TABLES: page("notes.md", "img/", "# Benchmark tables"),
        SUMMARY: summary_file,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only check that the generated files are current")
    args = ap.parse_args(argv)
    files = build()
    stale = [p for p, text in files.items() if not p.is_file() or p.read_text() != text]
    figures = [f for f in FIGURES if (BENCH / f).is_file()]
    stale_fig = [
        f
        for f in figures
        if not (DOCS / "img" / f).is_file() or (DOCS / "img" / f).read_bytes() != (BENCH / f).read_bytes()
    ]
    if args.check:
        for p in stale:
            print(f"out of date: {p.relative_to(ROOT)}")
        for f in stale_fig:
            print(f"out of date: docs/benchmarks/img/{f}")
        return 1 if stale or stale_fig else 0
    for p, text in files.items():
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        print(f"wrote {p.relative_to(ROOT)}")
    (DOCS / "img").mkdir(parents=True, exist_ok=True)
    for f in stale_fig:
        shutil.copyfile(BENCH / f, DOCS / "img" / f)
        print(f"copied benchmarks/{f} to docs/benchmarks/img/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
