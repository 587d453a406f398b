"""sine_jax.stats: Wilcoxon markers, Holm, Friedman ranks, formatting and tables."""

import numpy as np
import pytest
from scipy import stats as st

from sine_jax import stats as S


def test_holm_hand_worked():
    """Holm on p = (0.01, 0.04, 0.03, 0.005): sorted × (4, 3, 2, 1) = 0.02, 0.03, 0.06, 0.04,
    made monotone → 0.02, 0.03, 0.06, 0.06, returned in the input order."""
    adj = S.holm([0.01, 0.04, 0.03, 0.005])
    np.testing.assert_allclose(adj, [0.03, 0.06, 0.06, 0.02])


def test_holm_caps_at_one_and_ignores_nan():
    """Adjusted values never exceed 1; NaNs stay NaN and do not count as hypotheses."""
    adj = S.holm([0.5, np.nan, 0.9])
    assert np.isnan(adj[1])
    np.testing.assert_allclose(adj[[0, 2]], [1.0, 1.0])
    np.testing.assert_allclose(S.holm([0.02, np.nan]), [0.02, np.nan])


def test_friedman_ranks_tiny_matrix():
    """Three blocks × three algorithms, by hand: ranks (1,2,3), (2,1,3), (1,2,3) with a tie
    (1.5, 1.5, 3) in a fourth block → averages 1.375, 1.625, 3; χ² as scipy computes it."""
    x = np.array([[1.0, 2.0, 3.0], [5.0, 4.0, 6.0], [0.1, 0.2, 0.3], [7.0, 7.0, 9.0]])
    r = S.friedman(x, ["a", "b", "c"])
    np.testing.assert_allclose(r.avg_ranks, [1.375, 1.625, 3.0])
    assert list(r.place) == [1, 2, 3]
    ref = st.friedmanchisquare(*x.T)
    assert r.statistic == pytest.approx(ref.statistic) and r.pvalue == pytest.approx(ref.pvalue)
    assert r.n_blocks == 4


def test_friedman_drops_incomplete_blocks_and_two_algorithms():
    """A row with a NaN is dropped; with two algorithms the ranks exist but no χ² test."""
    r = S.friedman([[1, 2], [np.nan, 1], [3, 2]], ["a", "b"])
    assert r.n_blocks == 2 and r.n_dropped == 1
    np.testing.assert_allclose(r.avg_ranks, [1.5, 1.5])
    assert np.isnan(r.statistic)


def test_posthoc_z_and_holm():
    """Demšar z = (R_j − R_c)/sqrt(k(k+1)/(6N)) against the best rank, Holm over k−1 tests."""
    x = np.array([[1, 2, 3]] * 4, dtype=float)
    r = S.friedman(x, ["a", "b", "c"])
    ph = S.friedman_posthoc(r)
    se = np.sqrt(3 * 4 / 24.0)
    assert [p.b for p in ph] == ["b", "c"] and all(p.a == "a" for p in ph)
    assert ph[0].z == pytest.approx(1 / se) and ph[1].z == pytest.approx(2 / se)
    raw = [2 * st.norm.sf(1 / se), 2 * st.norm.sf(2 / se)]
    np.testing.assert_allclose([p.p for p in ph], raw)
    np.testing.assert_allclose([p.p_holm for p in ph], S.holm(raw))
    assert ph[1].reject and not ph[0].reject
    assert len(S.friedman_posthoc(r, all_pairs=True)) == 3


def test_wilcoxon_matches_scipy_and_degenerate_cases():
    """Paired p equals scipy's; all-zero differences, empty and constant samples give p = 1;
    mappings pair by common seeds; unequal lengths fall back to Mann–Whitney."""
    rng = np.random.default_rng(1)
    a, b = rng.normal(0, 1, 12), rng.normal(0.8, 1, 12)
    assert S.wilcoxon_p(a, b) == pytest.approx(st.wilcoxon(a, b).pvalue)
    assert S.wilcoxon_p([1, 2, 3], [1, 2, 3]) == 1.0
    assert S.wilcoxon_p([], []) == 1.0
    assert S.wilcoxon_p({0: 1.0, 1: 2.0, 7: 9.0}, {1: 2.0, 0: 1.0}) == 1.0
    assert S.wilcoxon_p([1, 2, 3], [1, 2, 3, 4]) == pytest.approx(
        st.mannwhitneyu([1, 2, 3], [1, 2, 3, 4]).pvalue
    )
    assert S.wilcoxon_p([5.0] * 3, [5.0] * 4) == 1.0


def test_tiny_samples_cannot_be_significant():
    """Five pairs all in one direction: exact two-sided p = 2/32 > 0.05 → equal; six → 2/64."""
    assert S.wilcoxon_p(np.arange(5.0), np.arange(5.0) + 1) == pytest.approx(0.0625)
    m = S.compare_to_best({"x": np.arange(5.0), "y": np.arange(5.0) + 1})
    assert m["x"].marker == "equal" and m["y"].marker == "equal" and m["x"].best
    m = S.compare_to_best({"x": np.arange(6.0), "y": np.arange(6.0) + 1})
    assert m["x"].marker == "better" and m["y"].marker == "worse"
    assert m["y"].p == pytest.approx(0.03125)


def test_compare_to_best_markers():
    """Best by mean; significantly worse → worse, a tie → equal and the best then ◆; a single
    algorithm or one with no values gets no marker."""
    rng = np.random.default_rng(0)
    base = rng.normal(100, 1, 10)
    m = S.compare_to_best({"good": base, "bad": base + 5, "same": base + rng.normal(0, 0.01, 10) * 0})
    assert m["good"].best and m["good"].marker == "equal"  # "same" ties with it
    assert m["bad"].marker == "worse" and m["same"].marker == "equal"
    assert S.compare_to_best({"only": [1.0, 2.0]})["only"].marker == ""
    m = S.compare_to_best({"a": [1.0, 2.0], "none": []})
    assert m["none"].n == 0 and m["none"].marker == "" and m["a"].marker == ""
    assert S.marker_counts(["better", "worse", "worse", "equal"]) == "1/2/1"


def test_mean_std_format():
    """The paper's style, the LaTeX variant and the plain style."""
    assert S.fmt_mean_std(576.0, 21.0) == "5.76e+02 ± (2.10e+01)"
    assert S.fmt_mean_std(576.0, 21.0, "latex") == r"5.76e+02 $\pm$ (2.10e+01)"
    assert S.fmt_mean_std(576.0, 21.0, "plain") == "576.0 ± 21.0"
    assert S.fmt_mean_std(122000.0, 1300.0, "plain") == "122000 ± 1300"
    assert S.fmt_mean_std(1.5, None, "plain") == "1.500"
    assert S.mean_std([1.0, 3.0]) == (2.0, pytest.approx(np.sqrt(2.0)), 2)
    with pytest.raises(ValueError, match="style"):
        S.fmt_mean_std(1.0, 1.0, "fancy")


def test_comparison_table_renders():
    """A two-row table: bold best, markers, count row; Markdown, LaTeX and CSV agree."""
    s = {
        ("i1", "A"): [1.0, 2, 3, 4, 5, 6],
        ("i1", "B"): [2.0, 3, 4, 5, 6, 7],
        ("i2", "A"): [5.0, 5],
        ("i2", "B"): [5.0, 5],
    }
    t = S.comparison_table("T", ["i1", "i2"], ["A", "B"], s, row_header="inst")
    t.header = ["Budget x"]
    md = t.to_markdown()
    assert "**3.50e+00 ± (1.87e+00)** ▲" in md and "▼" in md and "| ▲/▼/◆ | 1/0/1 | 0/1/1 |" in md
    assert md.startswith("### T") and "> Budget x" in md
    tex = t.to_latex()
    assert r"\textbf{3.50e+00 $\pm$ (1.87e+00)} $\blacktriangle$" in tex and r"\begin{tabular}{lcc}" in tex
    rows = S.tables_to_csv([t]).strip().split("\n")
    assert rows[0].startswith("table,row,column,mean,std,n,marker,bold,text,note")
    assert len(rows) == 1 + 6
    assert ",i1,B,4.5," in rows[2] and ",worse," in rows[2]
