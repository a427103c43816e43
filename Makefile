# Two commands: `make serve` and `make test`. Each creates .venv when it is missing and installs
# the exact, hashed versions of the lock files (requirements.lock: run time; requirements-dev.lock:
# run time and every extra), then the project itself without dependencies.
# `make lock` regenerates both lock files from pyproject.toml (keeping the versions already
# pinned); `make lock-upgrade` moves every pin to the newest release the ranges allow.
PYTHON ?= python3
VENV ?= .venv
HOST ?= 127.0.0.1
PORT ?= 8000
BIN := $(VENV)/bin

LOCK := requirements.lock
DEV_LOCK := requirements-dev.lock
UV_VERSION := uv>=0.5,<1
# One universal resolution (every platform, Python 3.11 and up), hashed, from the default index.
UV_COMPILE = $(BIN)/uv pip compile pyproject.toml --quiet --generate-hashes --universal \
	--python-version 3.11 --custom-compile-command "make lock"

.PHONY: serve test lint bench clean lock lock-upgrade

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(LOCK) pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --require-hashes -r $(LOCK)
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $@

$(VENV)/.installed-dev: $(DEV_LOCK) pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --require-hashes -r $(DEV_LOCK)
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $@ $(VENV)/.installed

$(BIN)/uv: | $(BIN)/python
	$(BIN)/python -m pip install --quiet "$(UV_VERSION)"

# The lock files: run after changing a dependency in pyproject.toml, commit both files.
lock: | $(BIN)/uv
	$(UV_COMPILE) -o $(LOCK)
	$(UV_COMPILE) --all-extras -c $(LOCK) -o $(DEV_LOCK)

lock-upgrade: | $(BIN)/uv
	$(UV_COMPILE) --upgrade -o $(LOCK)
	$(UV_COMPILE) --all-extras --upgrade -c $(LOCK) -o $(DEV_LOCK)

serve: $(VENV)/.installed
	$(BIN)/python -m uvicorn api.main:app --host $(HOST) --port $(PORT)

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check planner api benchmarks tests
	$(BIN)/mypy planner api

# The suite in TEST_WORKERS processes (pytest-xdist), each file in one of them, so that a file's
# fixtures (a benchmark's run, a server) are built once; sized for the 2 cores of CI. The 15
# slowest tests are listed at the end: the suite's budget is 6 minutes on those 2 cores. First
# the numba loops are compiled once, by a solver process's warm-up (python -m api.plan, as the
# Docker image's build does, with the suite's SPM_NATIVE=0 and SPM_WARM_UP_COLLOCATION=0): in
# a fresh checkout every test process and every server the tests start compiled the same loops
# side by side before they were cached.
TEST_WORKERS ?= 2
test: lint
	SPM_NATIVE=0 SPM_WARM_UP_COLLOCATION=0 $(BIN)/python -m api.plan
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile --durations=15

# The three benchmarks, then the README's Benchmarks section and docs/benchmarks/ from them.
BENCH_OUT ?= out/bench
bench: $(VENV)/.installed-dev
	$(BIN)/python -m benchmarks.model_checks --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.paper --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.planners --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.perf --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.simulate --out $(BENCH_OUT)
	$(BIN)/python -m benchmarks.readme --results $(BENCH_OUT) --readme README.md

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis
