"""solve_batch sharded over 4 (forced host) devices equals the unsharded run exactly."""

import json
import os
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import json, numpy as np, jax, sine_jax as sj
    assert len(jax.devices()) == 4, jax.devices()
    rng = np.random.default_rng(0)
    prob = sj.Problem.balanced(sj.Instance.from_coords(rng.uniform(0, 100, (20, 2)), name="u20"), 2)
    kw = dict(seeds=range(3), lams=[0.0, 1.0], n_ants=6, n_iters=8, chunk=4)
    a = sj.solve_batch(prob, "sine", shard=True, **kw)
    b = sj.solve_batch(prob, "sine", shard=False, **kw)
    same = all(all(np.array_equal(p, q) for p, q in zip(x.routes, y.routes)) for x, y in zip(a, b))
    hist = all(np.array_equal(x.history["best"], y.history["best"]) for x, y in zip(a, b))
    print(json.dumps({"n": len(a), "routes": same, "history": hist}))
    """
)


def test_sharded_equals_unsharded():
    """6 runs padded to 8 and sharded over 4 CPU devices give the same routes and history."""
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu")
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res == {"n": 6, "routes": True, "history": True}
