"""How an algorithm plugs in: each Params family checks its own ranges; sine+ is one
Pipeline object (its options, preparation, engine spec and later phases), not hooks."""

from __future__ import annotations

from typing import NamedTuple

import pytest

import sine_jax as sj
from sine_jax.algorithms import sine_plus
from sine_jax.algorithms.spec import AlgorithmSpec
from sine_jax.colony.types import Params
from sine_jax.popsearch import GAParams, SAParams


@pytest.mark.parametrize(
    ("params", "msg"),
    [
        (Params(rho=0.0), r"rho: must be finite and lie in \(0, 1\], got 0.0"),
        (Params(Q=0.0), r"Q: must be finite and lie in \[1e-30, 1e\+30\]"),
        (Params(lam=2.0), r"lam: must lie in \[0, 1\], got 2.0"),
        (GAParams(p_cross=1.5), r"p_cross: must be finite and lie in \[0, 1\], got 1.5"),
        (SAParams(accept0=1.0), r"accept0: must be finite and lie in \(0, 1\), got 1.0"),
        (SAParams(mu=-1.0), r"mu: must be >= 0, got -1.0"),
    ],
)
def test_each_params_family_checks_its_own_ranges(params, msg):
    with pytest.raises(ValueError, match=msg):
        params.checked()


def test_valid_params_pass_unchanged():
    for p in (Params(), GAParams(), SAParams(), Params(eps=float("inf"), rho=1.0)):
        assert p.checked() is p


def test_solve_refuses_a_value_out_of_its_familys_range():
    prob = sj.Problem(sj.generators.uniform(10, seed=1), 2)
    with pytest.raises(ValueError, match=r"p_mut: must be finite and lie in \[0, 1\]"):
        sj.solve(prob, "ga", n_ants=4, n_iters=2, p_mut=2.0)


def test_a_params_class_without_ranges_is_refused():
    class Bare(NamedTuple):
        lam: float = 0.5
        mu: float = 0.0

    with pytest.raises(ValueError, match="params: Bare has no checked"):
        AlgorithmSpec(name="bare", engine=sj.ALGORITHMS["aco"].engine, params=Bare)


def test_sine_plus_is_one_pipeline_object():
    """sine+'s options, preparation, engine spec and later phases come from one object; no
    other algorithm has one."""
    spec = sj.ALGORITHMS["sine+"]
    assert isinstance(spec.pipeline, sine_plus.PlusPipeline)
    assert spec.options is sine_plus.PlusOptions
    others = [s for n, s in sj.ALGORITHMS.items() if n != "sine+"]
    assert all(s.pipeline is None and s.options is None for s in others)
    opt = spec.pipeline.parse({"ils_steps": 3, "n_ls": 2})
    assert opt == sine_plus.PlusOptions(ils_steps=3, n_ls=2)
    assert spec.pipeline.engine(opt).improve == sine_plus.PlusImprove(2, opt.ls_moves)
    with pytest.raises(ValueError, match=r"nope: unknown sine\+ option"):
        spec.pipeline.parse({"nope": 1})
