"""The demo (``make demo``): its embedded problem, and a full run (slow)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg
import numpy as np
import pytest

from sine_jax import demo


def test_demo_problem():
    """200 clustered targets plus a central depot, 4 robots with 50 targets each, seeded."""
    p = demo.demo_problem()
    assert p.n == 201 and p.n_robots == 4 and p.depots == 0
    lo, hi = p.bounds
    assert lo.tolist() == [50] * 4 and hi.tolist() == [50] * 4
    assert np.array_equal(p.instance.coords, demo.demo_problem().instance.coords)


@pytest.mark.slow
def test_demo_run(tmp_path):
    """A reduced demo writes both PNGs and returns one result per algorithm."""
    out = demo.run(tmp_path, n_iters=10, n_ants=4, front_iters=4, quiet=True)
    assert "sine" in out["results"] and out["front"]
    for f in out["files"]:
        img = mpimg.imread(f)
        assert img[..., :3].std() > 0.02
