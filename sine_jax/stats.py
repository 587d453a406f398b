"""Statistics and tables for comparing algorithms: Wilcoxon markers, Friedman ranks + Holm,
mean ± std formatting, and tables rendered as Markdown, LaTeX and CSV.

HOST only (numpy + scipy). The conventions follow the paper's tables (§5):

* **Per cell** (one instance, one team size, one metric): the algorithm with the lowest mean is
  the *best*; every other algorithm is compared with it by a two-sided Wilcoxon signed-rank
  test on the runs paired by seed (:func:`compare_to_best`). Markers: ``better`` (▲),
  ``equal`` (◆), ``worse`` (▼) at ``α = 0.05``. The best gets ▲ when it is significantly better
  than every other algorithm, ◆ when at least one other ties with it.
* **Across cells**: Friedman average ranks (:func:`friedman`, ``scipy.stats.friedmanchisquare``
  for the omnibus test) and a post-hoc test (:func:`friedman_posthoc`): the rank z-statistic
  of Demšar (2006, JMLR 7, §3.2.2) — ``z = (R_i − R_j) / sqrt(k(k+1)/(6N))`` — of every algorithm
  against the best-ranked one (or all pairs), with Holm's step-down correction
  (:func:`holm`, written out by hand below).

Tiny samples are handled without errors: with fewer than 6 paired runs a two-sided exact
Wilcoxon test cannot reach ``p < 0.05`` (the smallest possible p is ``2/2^n``), so such cells are
``equal``; all-zero differences give ``p = 1``.
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats as _st

from ._text import text_table as text_table  # re-exported; its home has no scipy (the CLI)

ALPHA = 0.05
MARKERS = {"better": "▲", "equal": "◆", "worse": "▼", "": ""}
LATEX_MARKERS = {
    "better": r"$\blacktriangle$",
    "equal": r"$\blacklozenge$",
    "worse": r"$\blacktriangledown$",
    "": "",
}


# ------------------------------------------------------------------------------ Wilcoxon
def _paired(x, y) -> tuple[np.ndarray, np.ndarray, bool]:
    """Pair two samples: mappings by common keys (e.g. seeds), sequences by position.

    Returns ``(a, b, paired)``; ``paired`` is False when two sequences differ in length (then
    ``a, b`` are the whole samples, for an unpaired test).
    """
    if isinstance(x, Mapping) and isinstance(y, Mapping):
        keys = [k for k in x if k in y]
        return (
            np.asarray([x[k] for k in keys], dtype=float),
            np.asarray([y[k] for k in keys], dtype=float),
            True,
        )
    a = np.asarray(list(x.values()) if isinstance(x, Mapping) else x, dtype=float).ravel()
    b = np.asarray(list(y.values()) if isinstance(y, Mapping) else y, dtype=float).ravel()
    if a.size == b.size and not (isinstance(x, Mapping) or isinstance(y, Mapping)):
        return a, b, True
    return a, b, False


def wilcoxon_p(x, y) -> float:
    """Two-sided p-value of the Wilcoxon signed-rank test of paired samples ``x`` and ``y``.

    Args:
      x, y: equal-length sequences (paired by position) or mappings (paired by common keys,
        e.g. ``{seed: value}``). Samples that cannot be paired (sequences of different
        lengths) fall back to the unpaired Mann–Whitney U test.
    Returns:
      the p-value; ``1.0`` when there is nothing to test (no pair, all differences zero, or
      constant samples), never NaN.
    """
    a, b, paired = _paired(x, y)
    if not paired:
        if a.size == 0 or b.size == 0 or (np.ptp(np.concatenate([a, b])) == 0):
            return 1.0
        p = float(_st.mannwhitneyu(a, b, alternative="two-sided").pvalue)
        return 1.0 if not np.isfinite(p) else p
    d = a - b
    d = d[np.isfinite(d)]
    if d.size == 0 or np.all(d == 0):
        return 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            p = float(_st.wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)
        except ValueError:
            return 1.0
    return 1.0 if not np.isfinite(p) else p


@dataclass
class CellStat:
    """Summary of one algorithm in one cell.

    Attributes:
      mean, std: sample mean and standard deviation (``ddof=1``; 0 for one run).
      n: number of runs.
      marker: ``"better" | "equal" | "worse"`` (``""`` when there is nothing to compare).
      p: Wilcoxon p-value against the best (``nan`` for the best itself).
      best: the lowest mean of the cell.
    """

    mean: float
    std: float
    n: int
    marker: str = ""
    p: float = float("nan")
    best: bool = False


def mean_std(values) -> tuple[float, float, int]:
    """``(mean, std, n)`` of the finite values (``std`` with ``ddof=1``, 0 for one value)."""
    v = np.asarray(list(values.values()) if isinstance(values, Mapping) else values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan"), 0
    mean = float(v.mean())
    std = float(v.std(ddof=1)) if v.size > 1 else 0.0
    if std <= 1e-12 * max(1.0, abs(mean)):  # identical runs: float noise, not spread
        std = 0.0
    return mean, std, int(v.size)


def compare_to_best(samples: Mapping[str, object], alpha: float = ALPHA) -> dict[str, CellStat]:
    """Markers of one cell: every algorithm against the one with the lowest mean.

    Args:
      samples: ``{algorithm: values}``; values a sequence (paired by position) or a mapping
        ``{seed: value}`` (paired by seed). Lower is better.
      alpha: significance level.
    Returns:
      ``{algorithm: CellStat}`` in the input order. A non-best algorithm is ``worse`` when the
      test rejects at ``alpha`` (its mean is higher by construction) and ``equal`` otherwise;
      the best is ``better`` when every other algorithm is ``worse``, ``equal`` otherwise. An
      algorithm with no finite value gets no marker.
    """
    out = {a: CellStat(*mean_std(v)) for a, v in samples.items()}
    ok = [a for a, s in out.items() if s.n > 0]
    if not ok:
        return out
    best = min(ok, key=lambda a: (out[a].mean, ok.index(a)))
    out[best].best = True
    if len(ok) == 1:
        return out
    all_worse = True
    for a in ok:
        if a == best:
            continue
        p = wilcoxon_p(samples[a], samples[best])
        out[a].p = p
        if p < alpha and out[a].mean > out[best].mean:
            out[a].marker = "worse"
        else:
            out[a].marker = "equal"
            all_worse = False
    out[best].marker = "better" if all_worse else "equal"
    return out


def marker_counts(markers: Sequence[str]) -> str:
    """The paper's summary ``better/worse/equal`` count, e.g. ``"21/0/0"``."""
    ms = list(markers)
    return f"{ms.count('better')}/{ms.count('worse')}/{ms.count('equal')}"


# ------------------------------------------------------------------------------ Holm, Friedman
def holm(pvalues) -> np.ndarray:
    """Holm (1979) step-down adjusted p-values, in the input order.

    With ``m`` hypotheses and the p-values sorted ascending ``p_(1) <= … <= p_(m)``, the
    adjusted value is ``p̃_(i) = max_{j <= i} min(1, (m − j + 1) · p_(j))``; reject ``H_(i)``
    when ``p̃_(i) < α``. Written by hand (no statsmodels). NaN entries are ignored (stay NaN)
    and do not count towards ``m``.
    """
    p = np.asarray(pvalues, dtype=float).ravel()
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    m = idx.size
    running = 0.0
    for i, j in enumerate(idx[np.argsort(p[idx], kind="stable")]):
        running = max(running, min(1.0, (m - i) * p[j]))
        out[j] = running
    return out


@dataclass
class FriedmanResult:
    """Friedman average ranks over ``N`` blocks (rows) and ``k`` algorithms (columns).

    Attributes:
      names: the ``k`` algorithm names.
      avg_ranks: ``(k,)`` mean rank per algorithm (1 = best; ties share the average rank).
      place: ``(k,)`` 1-based position of each algorithm when sorted by average rank.
      statistic, pvalue: Friedman χ² and its p-value (NaN when ``k < 3`` or ``N < 2``).
      n_blocks: blocks used (rows with a value for every algorithm).
      n_dropped: incomplete rows left out.
    """

    names: list
    avg_ranks: np.ndarray
    place: np.ndarray
    statistic: float
    pvalue: float
    n_blocks: int
    n_dropped: int = 0
    posthoc: list = field(default_factory=list)


def friedman(matrix, names: Sequence[str]) -> FriedmanResult:
    """Friedman average ranks and omnibus test; lower values rank better.

    Args:
      matrix: ``(N, k)`` values, one row per block (e.g. an instance's mean per algorithm);
        rows holding a NaN are dropped.
      names: the ``k`` column names.
    Returns:
      a :class:`FriedmanResult` (its ``posthoc`` filled by :func:`friedman_posthoc`).
    """
    x = np.asarray(matrix, dtype=float)
    if x.ndim != 2 or x.shape[1] != len(names):
        raise ValueError(f"matrix: expected shape (N, {len(names)}), got {x.shape}")
    keep = np.all(np.isfinite(x), axis=1)
    x = x[keep]
    n, k = x.shape
    if n == 0:
        nan = np.full(k, np.nan)
        return FriedmanResult(list(names), nan, nan, float("nan"), float("nan"), 0, int((~keep).sum()))
    ranks = np.apply_along_axis(_st.rankdata, 1, x)
    avg = ranks.mean(axis=0)
    place = np.empty(k, dtype=int)
    place[np.argsort(avg, kind="stable")] = np.arange(1, k + 1)
    stat, pv = float("nan"), float("nan")
    if k >= 3 and n >= 2 and np.ptp(x, axis=1).any():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = _st.friedmanchisquare(*x.T)
        stat, pv = float(r.statistic), float(r.pvalue)
    return FriedmanResult(list(names), avg, place, stat, pv, n, int((~keep).sum()))


@dataclass
class PostHoc:
    """One post-hoc comparison: ``z`` on the average ranks, raw and Holm-adjusted p."""

    a: str
    b: str
    z: float
    p: float
    p_holm: float
    reject: bool


def friedman_posthoc(
    res: FriedmanResult, control: str | None = None, all_pairs: bool = False, alpha: float = ALPHA
) -> list[PostHoc]:
    """Post-hoc tests after :func:`friedman`, Holm-corrected.

    Demšar's (2006) rank statistic ``z = (R_a − R_b) / sqrt(k(k+1) / (6N))`` with a two-sided
    normal p-value, for every algorithm against ``control`` (default: the best-ranked one, the
    usual "Friedman + Holm" of García & Herrera 2008) or, with ``all_pairs``, every pair; the
    family is corrected with :func:`holm`. Stores the list in ``res.posthoc`` and returns it.
    """
    k, n = len(res.names), res.n_blocks
    if k < 2 or n < 1 or not np.all(np.isfinite(res.avg_ranks)):
        res.posthoc = []
        return []
    se = math.sqrt(k * (k + 1) / (6.0 * n))
    if all_pairs:
        pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    else:
        c = res.names.index(control) if control is not None else int(np.argmin(res.avg_ranks))
        pairs = [(c, j) for j in range(k) if j != c]
    z = np.array([(res.avg_ranks[j] - res.avg_ranks[i]) / se for i, j in pairs])
    p = 2.0 * _st.norm.sf(np.abs(z))
    ph = holm(p)
    res.posthoc = [
        PostHoc(res.names[i], res.names[j], float(z[t]), float(p[t]), float(ph[t]), bool(ph[t] < alpha))
        for t, (i, j) in enumerate(pairs)
    ]
    return res.posthoc


# ------------------------------------------------------------------------------ formatting
def _sci(x: float) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.2e}"


def _plain_decimals(mean: float) -> int:
    if not np.isfinite(mean) or mean == 0:
        return 2
    return int(min(4, max(0, 3 - math.floor(math.log10(abs(mean))))))


def fmt_mean_std(mean: float, std: float | None = None, style: str = "paper") -> str:
    """Format a mean and standard deviation.

    Styles: ``"paper"`` → ``5.76e+02 ± (2.10e+01)`` (the paper's ablation table); ``"latex"``
    → ``5.76e+02 $\\pm$ (2.10e+01)``; ``"plain"`` → ``576.0 ± 21.0`` (four significant
    digits of the mean, the std to the same decimals). ``std=None`` prints the mean only.
    """
    if style not in ("paper", "latex", "plain"):
        raise ValueError(f"style: expected 'paper', 'latex' or 'plain', got {style!r}")
    if style == "plain":
        d = _plain_decimals(mean)
        m = "nan" if not np.isfinite(mean) else f"{mean:.{d}f}"
        if std is None:
            return m
        s = "nan" if not np.isfinite(std) else f"{std:.{d}f}"
        return f"{m} ± {s}"
    pm = r"$\pm$" if style == "latex" else "±"
    if std is None:
        return _sci(mean)
    return f"{_sci(mean)} {pm} ({_sci(std)})"


# ------------------------------------------------------------------------------ tables
@dataclass
class Cell:
    """One table cell: a number (mean ± std, marker, bold) or free text, plus a note.

    ``note`` is appended in small print (e.g. the paper's value); ``flag`` is a footnote mark.
    ``extra`` holds raw fields written to CSV (e.g. ``p``, ``paper_mean``).
    """

    mean: float | None = None
    std: float | None = None
    n: int | None = None
    marker: str = ""
    bold: bool = False
    text: str | None = None
    note: str = ""
    flag: str = ""
    extra: dict = field(default_factory=dict)

    def render(self, fmt: str, style: str) -> str:
        if self.text is not None:
            body = _tex_escape(self.text) if fmt == "latex" else self.text
        elif self.mean is None:
            body = ""
        else:
            body = fmt_mean_std(self.mean, self.std, style)
            if fmt == "latex":
                body = body.replace("±", r"$\pm$")
        if self.bold and body:
            body = rf"\textbf{{{body}}}" if fmt == "latex" else f"**{body}**"
        mk = (LATEX_MARKERS if fmt == "latex" else MARKERS).get(self.marker, "")
        parts = [p for p in (body, mk) if p]
        s = " ".join(parts)
        if self.flag:
            s += rf"$^{{{self.flag}}}$" if fmt == "latex" else self.flag
        if self.note:
            s += (
                (r" {\tiny " + _tex_escape(self.note) + "}") if fmt == "latex" else f" <sub>{self.note}</sub>"
            )
        return s


def _tex_escape(s: str) -> str:
    rep = {"&": r"\&", "%": r"\%", "_": r"\_", "#": r"\#", "±": r"$\pm$", "≤": r"$\le$", "λ": r"$\lambda$"}
    rep.update({"κ": r"$\kappa$", "†": r"$^\dagger$", "×": r"$\times$", "Σ": r"$\Sigma$", "≥": r"$\ge$"})
    rep.update({MARKERS[k]: LATEX_MARKERS[k] for k in ("better", "equal", "worse")})
    return "".join(rep.get(c, c) for c in str(s))


@dataclass
class Table:
    """A titled table of :class:`Cell` rows, rendered as Markdown, LaTeX or CSV.

    Attributes:
      title: caption.
      columns: header (the first column labels the rows).
      rows: lists of cells (``str`` entries are converted to text cells).
      header: lines printed above the table (budget, machine, date …).
      notes: lines printed below it.
      label: LaTeX label.
    """

    title: str
    columns: list
    rows: list = field(default_factory=list)
    header: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    label: str = ""

    def add_row(self, cells: Sequence) -> None:
        if len(cells) != len(self.columns):
            raise ValueError(f"row: expected {len(self.columns)} cells, got {len(cells)}")
        self.rows.append([c if isinstance(c, Cell) else Cell(text=str(c)) for c in cells])

    def to_markdown(self, style: str = "paper") -> str:
        """GitHub Markdown: title, header lines, pipe table, notes."""
        out = [f"### {self.title}", ""]
        out += [f"> {h}" for h in self.header]
        if self.header:
            out.append("")
        out.append("| " + " | ".join(str(c) for c in self.columns) + " |")
        out.append("|" + "|".join(["---"] + [":---:"] * (len(self.columns) - 1)) + "|")
        for r in self.rows:
            out.append("| " + " | ".join(c.render("markdown", style).replace("|", "\\|") for c in r) + " |")
        if self.notes:
            out.append("")
            out += [f"{n}  " for n in self.notes]
        return "\n".join(out) + "\n"

    def to_latex(self, style: str = "paper") -> str:
        """A ``table`` float with a booktabs ``tabular`` (needs amssymb and booktabs)."""
        cols = "l" + "c" * (len(self.columns) - 1)
        out = [r"\begin{table}[htbp]", r"\centering"]
        out += [f"% {h}" for h in self.header]
        cap = _tex_escape(self.title)
        if self.header:
            cap += r" \\ {\footnotesize " + _tex_escape("; ".join(self.header)) + "}"
        out.append(rf"\caption{{{cap}}}")
        if self.label:
            out.append(rf"\label{{{self.label}}}")
        out += [r"\resizebox{\textwidth}{!}{%", rf"\begin{{tabular}}{{{cols}}}", r"\toprule"]
        out.append(" & ".join(rf"\textbf{{{_tex_escape(c)}}}" for c in self.columns) + r" \\")
        out.append(r"\midrule")
        for r in self.rows:
            out.append(" & ".join(c.render("latex", style) for c in r) + r" \\")
        out += [r"\bottomrule", r"\end{tabular}}"]
        for n in self.notes:
            out.append(r"\par{\footnotesize " + _tex_escape(n) + "}")
        out.append(r"\end{table}")
        return "\n".join(out) + "\n"

    def csv_rows(self) -> list[dict]:
        """One dict per cell: ``table, row, column, mean, std, n, marker, bold, text, note`` and
        the cell's ``extra`` fields."""
        out = []
        for r in self.rows:
            label = r[0].text if r[0].text is not None else ""
            for col, c in zip(self.columns[1:], r[1:]):
                d = {
                    "table": self.title,
                    "row": label,
                    "column": col,
                    "mean": "" if c.mean is None else repr(float(c.mean)),
                    "std": "" if c.std is None else repr(float(c.std)),
                    "n": "" if c.n is None else c.n,
                    "marker": c.marker,
                    "bold": int(c.bold),
                    "text": "" if c.text is None else c.text,
                    "note": c.note,
                }
                d.update({k: v for k, v in c.extra.items() if k not in d})
                out.append(d)
        return out

    def to_csv(self) -> str:
        """Long format, one line per cell (see :meth:`csv_rows`)."""
        return tables_to_csv([self])


def tables_to_csv(tables: Sequence[Table]) -> str:
    """Several tables in one long-format CSV (the union of their columns)."""
    rows = [d for t in tables for d in t.csv_rows()]
    cols = ["table", "row", "column", "mean", "std", "n", "marker", "bold", "text", "note"]
    for d in rows:
        cols += [k for k in d if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n", restval="")
    w.writeheader()
    for d in rows:
        w.writerow({k: ("" if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()})
    return buf.getvalue()


def comparison_table(
    title: str,
    row_labels: Sequence[str],
    columns: Sequence[str],
    samples: Mapping[tuple, object],
    alpha: float = ALPHA,
    counts: bool = True,
    row_header: str = "",
) -> Table:
    """A paper-style table: one row per label, one column per algorithm, every cell marked by
    :func:`compare_to_best` within its row and the row's best mean in bold.

    Args:
      samples: ``{(row_label, column): values}`` (sequences or ``{seed: value}``); missing
        keys give empty cells.
      counts: append the paper's ``▲/▼/◆`` count row.
    """
    t = Table(title, [row_header, *columns])
    tally: dict = {c: [] for c in columns}
    for r in row_labels:
        cell_samples = {c: samples[(r, c)] for c in columns if (r, c) in samples}
        stats = compare_to_best(cell_samples, alpha) if cell_samples else {}
        row = [Cell(text=str(r))]
        for c in columns:
            s = stats.get(c)
            if s is None or s.n == 0:
                row.append(Cell(text=""))
                continue
            tally[c].append(s.marker)
            row.append(Cell(s.mean, s.std, s.n, s.marker, s.best, extra={"p": s.p}))
        t.add_row(row)
    if counts:
        t.add_row([Cell(text="▲/▼/◆")] + [Cell(text=marker_counts(tally[c])) for c in columns])
    return t
