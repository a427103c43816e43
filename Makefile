# Two commands: `make serve` and `make test`. Each creates .venv when it is missing.
PYTHON ?= python3
VENV ?= .venv
HOST ?= 127.0.0.1
PORT ?= 8000
BIN := $(VENV)/bin

.PHONY: serve test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-dev: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@ $(VENV)/.installed

serve: $(VENV)/.installed
	$(BIN)/python -m uvicorn api.main:app --host $(HOST) --port $(PORT)

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check planner api benchmarks tests
	$(BIN)/mypy planner api

test: lint
	$(BIN)/python -m pytest

# The three benchmarks, then the README's Benchmarks section and docs/benchmarks/ from them.
BENCH_OUT ?= out/bench
bench: $(VENV)/.installed-dev
	$(BIN)/python -m benchmarks.model_checks --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.paper --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.planners --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.perf --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.readme --results $(BENCH_OUT) --readme README.md

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis
