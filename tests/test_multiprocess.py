"""Two local processes (``jax.distributed.initialize`` with a localhost coordinator, 2 CPU
devices each) run ``solve_batch`` over the global set of 4 devices and get exactly the results
of one process with 4 devices (and of the unsharded run). It takes 74–92 s on the 2-core CI
machine (three fresh processes, each compiling sine and sine+), so it runs with ``-m slow``
(``make test-all``)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import json, sys
    pid, nproc, port = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    import jax
    if nproc > 1:
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
        jax.distributed.initialize(f"localhost:{port}", num_processes=nproc, process_id=pid)
    import numpy as np, sine_jax as sj
    assert len(jax.devices()) == 4 and len(jax.local_devices()) == 4 // nproc
    rng = np.random.default_rng(0)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (24, 2)), name="u24")
    out = {}
    for alg, prob in (("sine", sj.Problem.balanced(inst, 2)), ("sine+", sj.Problem(inst, 3, depots=0))):
        kw = dict(seeds=range(3), lams=[0.0, 1.0], n_ants=6, n_iters=6, chunk=3)
        if alg == "sine+":
            kw["ils_steps"] = 4
        runs = sj.solve_batch(prob, alg, **kw)
        out[alg] = [
            {"routes": [r.tolist() for r in x.routes], "objective": x.objective,
             "best": x.history["best"].tolist()}
            for x in runs
        ]
        if len(out) == 1:
            one = sj.solve_batch(prob, alg, shard=False, **kw)
            out["unsharded"] = [[r.tolist() for r in x.routes] for x in one]
    print("RESULT " + json.dumps(out))
    """
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def _run(nproc: int, devices_each: int) -> list[dict]:
    env = dict(
        os.environ,
        XLA_FLAGS=f"--xla_force_host_platform_device_count={devices_each}",
        JAX_PLATFORMS="cpu",
        SINE_JAX_NO_CACHE="1",
    )
    port = str(_free_port())
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", SCRIPT, str(i), str(nproc), port],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(nproc)
    ]
    outs = []
    for p in procs:
        try:
            so, se = p.communicate(timeout=300)
        except BaseException:  # a hung process (or an interrupt): stop every one of them
            for q in procs:
                q.kill()
            raise
        assert p.returncode == 0, se[-3000:]
        line = [x for x in so.splitlines() if x.startswith("RESULT ")][-1]
        outs.append(json.loads(line[len("RESULT ") :]))
    return outs


@pytest.mark.slow
def test_two_processes_equal_one():
    two = _run(2, 2)
    (one,) = _run(1, 4)
    assert two[0] == two[1]  # every process holds the whole result
    assert two[0] == one
    assert one["sine"] and all(x["routes"] for x in one["sine+"])
    assert [x["routes"] for x in one["sine"]] == one["unsharded"]
