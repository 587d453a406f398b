"""sine_jax._xla_flags: sine_jax.configure(cpu_kernels=True) puts the small-loop option into
XLA_FLAGS only before JAX's backend starts, keeps the user's flags, reports whether it is in
effect, and takes back what it added with cpu_kernels=False; importing sine_jax sets nothing."""

import json
import os
import subprocess
import sys

from sine_jax import _xla_flags as xf

_PROBE = (
    "import json, os, sys\n"
    "if sys.argv[1] == 'started':\n"
    "    import jax; jax.devices()\n"
    "import sine_jax, jax\n"
    "imported = os.environ.get('XLA_FLAGS', '')\n"
    "small = sine_jax.configure(cache=False, cpu_kernels=sys.argv[1] != 'off').cpu_kernels\n"
    "print(json.dumps({'small': small, 'flags': os.environ.get('XLA_FLAGS', ''), 'imported': imported,"
    " 'devices': len(jax.devices())}))\n"
)


def _probe(mode, **env):
    e = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "SINE_JAX_XLA_FLAGS")}
    e.update(env, JAX_PLATFORMS="cpu")
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, mode], env=e, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_configure_takes_back_what_it_added(monkeypatch):
    """configure(False) after configure(True), before the backend starts: XLA_FLAGS as before
    (unset stays unset)."""
    monkeypatch.setattr(xf, "_initialized", lambda: False)
    for before in (None, "--a=1"):
        if before is None:
            monkeypatch.delenv("XLA_FLAGS", raising=False)
        else:
            monkeypatch.setenv("XLA_FLAGS", before)
        monkeypatch.delenv("SINE_JAX_XLA_FLAGS", raising=False)
        assert xf.configure(True) and xf.KEY in os.environ["XLA_FLAGS"]
        assert not xf.configure(False) and os.environ.get("XLA_FLAGS") == before


def test_flag_strings():
    entry = f"{xf.KEY}={xf.THRESHOLD}"
    assert xf.with_option("") == f"--xla_backend_extra_options={entry}"
    assert xf.with_option("--a=1") == f"--a=1 --xla_backend_extra_options={entry}"
    assert (
        xf.with_option("--xla_backend_extra_options=k=v --b")
        == f"--xla_backend_extra_options=k=v,{entry} --b"
    )
    assert xf.threshold(xf.with_option("--a=1")) == xf.THRESHOLD
    assert xf.threshold("--a=1") is None and xf.threshold(f"--xla_backend_extra_options={xf.KEY}=5") == 5


def test_set_before_the_backend_starts_and_not_after():
    fresh = _probe("fresh", XLA_FLAGS="--xla_force_host_platform_device_count=2")
    assert fresh["small"] and xf.KEY in fresh["flags"] and fresh["devices"] == 2  # the user's flag kept
    assert fresh["imported"] == "--xla_force_host_platform_device_count=2"  # the import set nothing
    user = "--xla_force_host_platform_device_count=3"
    none = _probe("off", XLA_FLAGS=user)  # cpu_kernels=False: nothing added
    assert not none["small"] and none["flags"] == user and none["devices"] == 3
    late = _probe("started")  # JAX started first: XLA_FLAGS is no longer read, so left alone
    assert not late["small"] and xf.KEY not in late["flags"]
    off = _probe("fresh", SINE_JAX_XLA_FLAGS="0")
    assert not off["small"] and xf.KEY not in off["flags"]
    own = _probe("fresh", XLA_FLAGS=f"--xla_backend_extra_options={xf.KEY}=4096")  # the user's value stands
    assert not own["small"] and own["flags"].count(xf.KEY) == 1
