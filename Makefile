# Quick start: `make demo` and `make test` (each creates .venv on first use).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

export SINE_JAX_DATA ?= $(abspath ../shared/tsplib)

.PHONY: install demo test test-all bench bench-gpu lint docs results results-data clean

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
	$(BIN)/python -m pip install -q -c benchmarks/constraints.txt -e '.[bench]'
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

# The documentation site: mkdocs-material + mkdocstrings into site/, every warning an error.
DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install -q -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

# benchmarks/RESULTS.md and the site's benchmark tables, regenerated from the stored records.
results: $(STAMP)
	$(BIN)/python benchmarks/report.py

# The run outputs of the paper's studies (git-ignored here): from the data branch where the
# clone has it, else from main's last commit that still held them (6e8d55c^, in every clone).
results-data:
	if git rev-parse -q --verify data^{commit} >/dev/null; then git archive data experiments/results | tar -x; \
	else git archive 6e8d55c^ experiments/results | tar -x; fi

clean:
	rm -rf $(VENV) out .pytest_cache
