#!/usr/bin/env bash
# GPU speed benchmark: installs the CUDA build of JAX into .venv and runs benchmarks/speed.py with
# larger batches. Usage (on a machine with an NVIDIA GPU): make bench-gpu
set -euo pipefail
cd "$(dirname "$0")/.."
test -x .venv/bin/python || python3 -m venv .venv
.venv/bin/python -m pip install -q -e '.[dev]'
.venv/bin/python -m pip install -q -U "jax[cuda12]"
.venv/bin/python -c "import jax; print(jax.devices())"
.venv/bin/python benchmarks/speed.py --sizes 51,1002,1577,5915,11849 --ants 50,400,2000 --batches 1,32,256 --no-baselines "$@"
