"""Every figure renders to a real, non-blank PNG of the expected size (Agg backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest

import sine_jax as sj
from sine_jax import plotting, priors
from sine_jax.pareto import Point, non_dominated

DPI = 50
SIZE = (4.0, 3.0)  # inches → 200 × 150 pixels


def _square_problem(depots=None):
    xy = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [3, 0], [4, 0], [4, 1], [3, 1]], dtype=float)
    return sj.Problem(sj.Instance.from_coords(xy, name="two-squares"), 2, depots=depots)


def _render(ax, path):
    """Save the figure of ``ax`` at a fixed size (no tight bbox) and read it back."""
    fig = ax.figure
    fig.set_size_inches(*SIZE)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return mpimg.imread(path)


def _check_image(img):
    assert img.shape[:2] == (int(SIZE[1] * DPI), int(SIZE[0] * DPI))
    rgb = img[..., :3]
    assert rgb.std() > 0.02, "blank image"
    assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 5, "too few colours for a plot"


class _FakeResult:
    def __init__(self, name, seed, best):
        self.algorithm, self.seed = name, seed
        self.history = {
            "best": np.asarray(best),
            "iter_best": np.asarray(best) + 1.0,
            "mean": np.asarray(best) + 2.0,
        }


def test_plot_routes_free(tmp_path):
    """Free-cycle routes with the MST overlay render, on a given ax which is returned."""
    prob = _square_problem()
    _fig, ax = plt.subplots()
    out = plotting.plot_routes(prob, [[0, 1, 2, 3], [4, 5, 6, 7]], ax=ax, backbone=True, title="t")
    assert out is ax
    assert len(ax.get_lines()) == 2 and ax.get_title() == "t"
    _check_image(_render(ax, tmp_path / "r.png"))


def test_plot_routes_depots_and_colours(tmp_path):
    """Per-robot depots are drawn as stars and every robot gets a distinct colour."""
    prob = _square_problem(depots=[0, 4])
    ax = plotting.plot_routes(prob, [[1, 2, 3], [5, 6, 7]])
    cols = [tuple(l.get_color()) for l in ax.get_lines()]
    assert len(set(cols)) == 2
    assert any(c.get_label() == "depot" for c in ax.collections)
    _check_image(_render(ax, tmp_path / "d.png"))


def test_route_colors_distinct():
    """route_colors gives m distinct colours beyond the qualitative maps too."""
    for m in (3, 12, 30):
        assert len(set(plotting.route_colors(m))) == m


def test_plot_routes_rejects_wrong_count():
    """A route list of the wrong length is a ValueError naming routes."""
    with pytest.raises(ValueError, match="routes"):
        plotting.plot_routes(_square_problem(), [[0, 1, 2, 3, 4, 5, 6, 7]])


def test_plot_partition(tmp_path):
    """plot_partition (re-exported from priors) renders a partition."""
    prob = _square_problem()
    labels = priors.partition(prob, method="angle")
    ax = plotting.plot_partition(prob, labels)
    _check_image(_render(ax, tmp_path / "p.png"))


def test_plot_convergence_inputs(tmp_path):
    """plot_convergence takes a result, a list, a dict of lists and a bare history dict."""
    a, b = _FakeResult("sine", 0, [5, 4, 3, 3]), _FakeResult("aco", 1, [6, 6, 5, 4])
    for obj, n in ((a, 1), ([a, b], 2), ({"x": [a, b], "y": a}, 3), (a.history, 1)):
        ax = plotting.plot_convergence(obj, iter_best=False)
        assert len(ax.get_lines()) == n
        plt.close(ax.figure)
    ax = plotting.plot_convergence([a, b], iter_best=True, logy=True)
    _check_image(_render(ax, tmp_path / "c.png"))


def test_plot_convergence_marks_the_phases(tmp_path):
    """A record over two phases: one line per run, a dotted line where the second phase
    begins (labelled with its name), against the step or the wall time; an unknown axis or a
    history without stamps is a ValueError."""
    h = {
        "best": [9.0, 8.0, 8.0, 6.0, 5.0],
        "time": [0.5, 0.5, 1.0, 1.2, 1.4],
        "phase": ["colony", "colony", "colony", "ils", "ils"],
    }
    for x, at in (("step", 3.5), ("time", 1.1)):
        ax = plotting.plot_convergence(h, x=x)
        lines = ax.get_lines()
        assert len(lines) == 2 and lines[1].get_xdata()[0] == pytest.approx(at)
        assert [t.get_text() for t in ax.texts] == ["ils"]
        _check_image(_render(ax, tmp_path / f"{x}.png"))
    with pytest.raises(ValueError, match="x: must be one of"):
        plotting.plot_convergence(h, x="wall")
    with pytest.raises(ValueError, match="history\\['time'\\]"):
        plotting.plot_convergence({"best": [3.0, 2.0]}, x="time")


def test_plot_pareto_with_reference(tmp_path):
    """plot_pareto draws the front, reference dicts / lists and dominated points."""
    pts = [
        Point(lam=l, total=t, max=m, routes=[], seed=0)
        for l, t, m in ((0, 10, 3), (0.5, 8, 4), (1, 7, 6), (1, 9, 5))
    ]
    front = non_dominated(pts)
    assert [p.total for p in front] == [7, 8, 10]
    ax = plotting.plot_pareto(
        front, reference={"paper SINE": (9.0, 4.5), "other": [(11, 5), (12, 4)]}, dominated=[pts[3]]
    )
    _check_image(_render(ax, tmp_path / "f.png"))
    ax = plotting.plot_pareto([(1, 2), (2, 1)], reference=[(1.5, 1.5)], annotate=False)
    _check_image(_render(ax, tmp_path / "g.png"))


def test_plot_map_background(tmp_path):
    """The land/sea background draws an image under lat/lon routes (skipped without the package)."""
    pytest.importorskip("global_land_mask")
    rng = np.random.default_rng(0)
    ll = np.c_[rng.uniform(-75.5, -73.5, 12), rng.uniform(160, 168, 12)]
    prob = sj.Problem(sj.Instance.from_latlon(ll, name="ant12"), 2, depots=[0, 1])
    _fig, ax = plt.subplots()
    bbox = plotting.latlon_bbox(prob)
    assert (
        bbox[0] < ll[:, 0].min()
        and bbox[1] > ll[:, 0].max()
        and bbox[2] < ll[:, 1].min()
        and bbox[3] > ll[:, 1].max()
    )
    assert plotting.plot_map_background(ax, bbox, resolution=60) is ax
    assert len(ax.get_images()) == 1
    mask = plotting.land_mask(bbox, resolution=60)
    assert mask.any() and (~mask).any(), "the Ross Sea coast has both land and sea"
    plotting.plot_routes(prob, [list(range(2, 7)), list(range(7, 12))], ax=ax)
    _check_image(_render(ax, tmp_path / "m.png"))


def test_plot_map_background_bad_bbox():
    """A malformed bbox is a ValueError naming latlon_bbox."""
    with pytest.raises(ValueError, match="latlon_bbox"):
        plotting.plot_map_background(None, (10, 5, 0, 1))


def test_savefig_creates_folder(tmp_path):
    """savefig writes into a new folder and closes the figure."""
    ax = plotting.plot_routes(_square_problem(), [[0, 1, 2, 3], [4, 5, 6, 7]])
    n_before = len(plt.get_fignums())
    plotting.savefig(ax, tmp_path / "sub" / "x.png")
    assert (tmp_path / "sub" / "x.png").stat().st_size > 1000
    assert len(plt.get_fignums()) == n_before - 1
