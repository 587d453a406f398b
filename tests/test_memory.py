"""The memory model (``layout.memory_estimate``) against the measured peak of a preparation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np, sine_jax as sj
    from sine_jax.algorithms.sine_plus import prepare_plus
    from sine_jax.layout import memory_estimate, peak_bytes, prepare
    def hwm():
        # this process's own peak (VmHWM; ru_maxrss would keep the forking parent's across exec)
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    n, m, dense = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "dense"
    inst = sj.Instance.from_coords(np.random.default_rng(0).uniform(0, 1000, (n, 2)), name=f"u{n}")
    prob = sj.Problem(inst, m)
    base = hwm()
    if dense:  # the dense layout, no LS
        prep = prepare(prob, 20, "kmeans", sparse=False)
        prep.arrays.dist.block_until_ready()
        ls = 0
    else:  # sine+'s: the sparse layout (candidate lists are on at this width) and the LS arrays
        prep = prepare_plus(prob, n_ants=20, partition="kmeans")
        prep.arrays.ls.D.block_until_ready()
        ls = prep.layout.members.size
    assert prep.cfg.sparse != dense
    peak = hwm()
    est = memory_estimate(
        m, prep.layout.width, 20, ls_nodes=ls, n_cand=prep.cfg.n_cand * prep.cfg.sparse, n_nodes=prob.n
    )
    print(json.dumps({"base": base, "peak": peak, "est": peak_bytes(est)["host"]}))
    """
)


pytestmark = pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs Linux /proc")


def _measure(n: int, m: int, layout: str) -> dict:
    env = dict(os.environ, JAX_PLATFORMS="cpu", SINE_JAX_NO_CACHE="1")
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(n), str(m), layout],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("layout", ["sparse", "dense"])
def test_estimate_bounds_the_measured_peak(layout):
    """3000 targets, one robot (a 3072-wide block; sparse: sine+'s preparation, with its LS over
    the same 3072 slots; dense: the colony's alone): the peak host memory of the preparation
    above the process's start lies within 0.6–1.3 × the estimate (on a CPU backend the device
    arrays live in host memory too; the peak is the priors' dense MST or the blocks, whichever is
    larger: ``layout.peak_bytes``). Measured: sparse 438 MB against 432 MB estimated (the MST's
    peak), dense 455 MB against 643 MB."""
    r = _measure(3000, 1, layout)
    grown = r["peak"] - r["base"]
    est = r["est"]
    assert est > 1e9 * 0.4  # a size where the model, not the baseline, dominates
    assert 0.6 * est <= grown <= 1.3 * est, (grown / 2**20, est / 2**20)
