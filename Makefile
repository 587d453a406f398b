# Quick start: `make demo` and `make test` (each creates .venv on first use).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

export SINE_JAX_DATA ?= $(abspath ../shared/tsplib)

.PHONY: install demo test test-all bench bench-gpu lint clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,geo]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m sine_jax.demo --out out

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --durations=20

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ''

bench: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[bench]'
	$(BIN)/python benchmarks/priors_bench.py
	$(BIN)/python benchmarks/speed.py
	$(BIN)/python benchmarks/sine_paper.py speed

bench-gpu:
	bash benchmarks/gpu.sh

lint: $(STAMP)
	$(BIN)/ruff check sine_jax tests benchmarks experiments notebooks
	$(BIN)/ruff format --check sine_jax tests benchmarks experiments notebooks
	$(BIN)/mypy
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) out .pytest_cache
