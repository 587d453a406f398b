#!/usr/bin/env bash
# One short GPU run (about 5 minutes on an H100): ant-steps/s of the colony on pr1002, rl5915 and
# rl11849 (one robot, 50 and 400 ants), batch scaling (1, 32, 256 seeds) on pr1002 and rl5915,
# sine+'s colony iterations/s and ILS rounds/s on pr1002 (4 robots, shared depot), and the peak
# device memory after each row. Rows are printed (markdown) and written as JSON lines to
# $OUT/gpu_speed.jsonl (or ./gpu_speed.jsonl).
#
# Nothing is installed: it uses the machine's python3 (a CUDA build of JAX; set PYTHON to choose
# another) and this checkout on PYTHONPATH, so it runs offline. The TSPLIB files come from
# $SINE_JAX_DATA; where they are missing, uniform instances of the same sizes stand in (the
# table's n says which). Through the device tool:
#   run(command="bash benchmarks/gpu.sh", timeout_s=540)
# then record the figures with the card's name (printed first) in benchmarks/RESULTS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
export SINE_JAX_NO_CACHE=${SINE_JAX_NO_CACHE:-1}
OUTDIR=${OUT:-.}
"$PY" - <<'PY'
import jax
d = jax.devices()[0]
print(f"# device: {d.device_kind} ({d.platform}), {len(jax.devices())} device(s), jax {jax.__version__}")
PY
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || true
exec timeout "${GPU_BENCH_TIMEOUT:-480}" "$PY" benchmarks/speed.py \
  --sizes 1002,5915,11849 --ants 50,400 --batches 1,32,256 --batch-max-n 5915 --iters 5 \
  --plus-sizes 1002 --no-baselines --json "$OUTDIR/gpu_speed.jsonl" "$@"
