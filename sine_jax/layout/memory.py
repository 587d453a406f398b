"""The memory model: the bytes a block layout needs on the host and on the device
(:func:`memory_estimate`), the memory available now, and the refusal up front of a layout
that does not fit (:func:`check_memory`)."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, TypedDict

import jax

from .. import priors
from ..problem.problem import Problem

if TYPE_CHECKING:
    from typing_extensions import Unpack

#: Bytes per entry of the ``m × W × W`` block arrays: the host's float64 build (distances and
#: their temporaries, log η) and the float32 device copies (distances, log η, backbone, τ, the
#: logits of an iteration). Checked on rl5915 with one robot (35 M entries): peak RSS of
#: ``prepare`` 2.47 GB against the estimate's 2.38 GB plus JAX's ~0.3 GB baseline.
HOST_BYTES_PER_ENTRY = 48
DEVICE_BYTES_PER_ENTRY = 20
#: The same in the sparse layout, per ``W × W`` entry: the float32 distances, on the host and
#: on the device (none with distances from coordinates, :func:`use_points`); and per
#: candidate entry (host and device alike): log η, backbone, τ and the logits in float32 plus
#: their float64 build.
SPARSE_HOST_BYTES_PER_ENTRY = 4
SPARSE_DEVICE_BYTES_PER_ENTRY = 4
SPARSE_BYTES_PER_CAND = 40
#: The sparse build's temporaries: a few float64 chunks of ``PAIR_CHUNK`` entries.
SPARSE_CHUNK_BYTES = 4 * 8 * 4_000_000
#: Host bytes per node pair of the priors' dense MST (the distance matrix and scipy's copies):
#: measured 436 MB at 3000 nodes.
PRIOR_BYTES_PER_PAIR = 48
#: Device bytes per (ant, robot, slot) of one iteration: tours, visited masks, the step's
#: logits and noise rows, the lengths' gathers (plus, transiently, up to 64 MB of noise drawn
#: in bulk: :data:`sine_jax.colony.construct.BULK_NOISE_MAX`).
DEVICE_BYTES_PER_ANT_SLOT = 16
#: Bytes per entry of the local search's ``N × N`` distances (sine+'s ILS, ``local_search=``):
#: the host's float64 build and the float32 device copy (the candidate search goes by row
#: chunks of :data:`~sine_jax.problem.problem.PAIR_CHUNK` entries, a constant on top).
HOST_BYTES_PER_LS_ENTRY = 8
DEVICE_BYTES_PER_LS_ENTRY = 4


class LayoutSizes(TypedDict, total=False):
    """The sizes :func:`check_memory` takes as keywords, as for :func:`memory_estimate`
    (each 0 / ``False`` when not given)."""

    n_ants: int
    ls_nodes: int
    n_cand: int
    points: bool
    ls_points: bool


def memory_estimate(
    m: int,
    width: int,
    n_ants: int = 0,
    ls_nodes: int = 0,
    n_cand: int = 0,
    n_nodes: int = 0,
    points: bool = False,
    ls_points: bool = False,
) -> dict[str, int]:
    """Bytes the block layout of ``m`` blocks of width ``W`` needs, with ``n_ants`` ants per
    iteration and a local search over ``ls_nodes`` LS nodes: ``{"host", "device", "priors"}``.
    ``n_cand > 0``: the sparse layout (the distances alone stay ``W × W``, built in float32 by
    row chunks; τ, log η, the backbone and the logits are ``W × n_cand`` per block).
    ``n_nodes``: the instance's size, for the host priors' transient peak before the blocks
    are built (the dense MST up to :data:`~sine_jax.priors.DENSE_MST_MAX` nodes). On a CPU
    backend the device arrays live in host memory too: the peak is then about
    ``max(priors, host + device)`` (:func:`peak_bytes`). ``tests/test_memory.py`` checks it
    against the measured peak of a preparation. ``points`` / ``ls_points``: the colony's / the
    local search's distances are computed from coordinates (:func:`use_points`), so their
    ``W × W`` / ``N × N`` entries cost nothing (the coordinates are in the per-slot terms)."""
    entries = 0 if points else int(m) * int(width) ** 2
    ants = int(n_ants) * int(m) * int(width) * DEVICE_BYTES_PER_ANT_SLOT
    ls = 0 if ls_points else int(ls_nodes) ** 2
    if n_cand > 0:
        few = int(m) * int(width) * int(n_cand)
        host = entries * SPARSE_HOST_BYTES_PER_ENTRY + few * SPARSE_BYTES_PER_CAND + SPARSE_CHUNK_BYTES
        device = entries * SPARSE_DEVICE_BYTES_PER_ENTRY + few * SPARSE_BYTES_PER_CAND
    else:
        host, device = entries * HOST_BYTES_PER_ENTRY, entries * DEVICE_BYTES_PER_ENTRY
    dense_mst = 0 < int(n_nodes) <= priors.DENSE_MST_MAX
    return {
        "host": host + ls * HOST_BYTES_PER_LS_ENTRY,
        "device": device + ants + ls * DEVICE_BYTES_PER_LS_ENTRY,
        "priors": int(n_nodes) ** 2 * PRIOR_BYTES_PER_PAIR if dense_mst else 0,
    }


def peak_bytes(est: dict[str, int], device_separate: bool = False) -> dict[str, int]:
    """The peaks an estimate (:func:`memory_estimate`) implies: ``{"host", "device"}``; with
    the device's memory apart from the host's (an accelerator) or not (a CPU backend)."""
    if device_separate:
        return {"host": max(est["priors"], est["host"]), "device": est["device"]}
    return {"host": max(est["priors"], est["host"] + est["device"]), "device": 0}


def available_memory() -> dict[str, int | None]:
    """Bytes available now: ``{"host": MemAvailable (Linux; else physical memory), "device": the
    accelerator's limit, or None on a CPU backend}``."""
    host = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    host = int(line.split()[1]) * 1024
                    break
    except OSError:
        pass
    if host is None:
        try:
            host = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            host = None
    device = None
    try:
        dev = jax.devices()[0]
        if dev.platform != "cpu":
            device = (dev.memory_stats() or {}).get("bytes_limit")
    except Exception:
        device = None
    return {"host": host, "device": device}


def check_memory(problem: Problem, width: int, **sizes: Unpack[LayoutSizes]) -> None:
    """Refuse up front (``ValueError`` naming the size, the estimate and the way out) a layout
    of blocks of width ``width`` whose estimate (:func:`memory_estimate` of ``problem``'s robots
    and nodes and ``sizes``: ``n_cand > 0`` the sparse layout, ``points`` / ``ls_points``
    distances from coordinates) does not fit the memory available now."""
    m = problem.n_robots
    est = memory_estimate(m, width, n_nodes=problem.n, **sizes)
    n_ants, ls_nodes, n_cand = sizes.get("n_ants", 0), sizes.get("ls_nodes", 0), sizes.get("n_cand", 0)
    avail = available_memory()
    need = peak_bytes(est, device_separate=avail["device"] is not None)
    host_need = need["host"]
    gib = 2.0**30
    problems = []
    if avail["host"] is not None and host_need > avail["host"]:
        problems.append(f"{host_need / gib:.1f} GiB of host memory, {avail['host'] / gib:.1f} GiB available")
    if avail["device"] is not None and est["device"] > avail["device"]:
        problems.append(f"{est['device'] / gib:.1f} GiB on the device, {avail['device'] / gib:.1f} GiB there")
    if problems:
        raise ValueError(
            f"problem: {problem.instance.name} with {m} robot(s) and {n_ants} ants needs {m} "
            f"{'sparse ' if n_cand else 'dense '}block(s) of {width} × {width} slots"
            + (f" and a local search over {ls_nodes} nodes" if ls_nodes else "")
            + f": about {' and '.join(problems)} (estimate); use more robots (blocks of about "
            f"⌈n/m⌉ targets), fewer ants or a smaller instance"
        )
