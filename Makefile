# Two commands for a fresh machine (see README):
#   make run   - set everything up, start the console on the embedded default (simulated
#                machine, SQLite in ./data): http://127.0.0.1:8000
#   make test  - set everything up, run every check and test
PY ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out/simulate

.PHONY: setup system-deps run simulate test bench-can bench-load lint typecheck layers bench clean

$(BIN)/hexatest: pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(BIN)/hexatest

setup: $(BIN)/hexatest

run: setup
	$(BIN)/hexatest serve

simulate: setup
	$(BIN)/hexatest simulate six-component --variant sine --controller adaptive --out $(OUT)

lint: setup
	$(BIN)/ruff check engine server tests benchmarks web docs/examples
	$(BIN)/ruff format --check engine server tests benchmarks docs/examples

typecheck: setup
	$(BIN)/mypy

layers: setup
	$(BIN)/lint-imports

# System packages the tests need: Debian's Chromium (the browser tests; Playwright cannot
# download browsers here) and the PostgreSQL server (the storage and API suites run on it too).
SUDO := $(shell [ "$$(id -u)" -eq 0 ] || echo sudo)
system-deps:
	@if ! command -v chromium >/dev/null || ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then \
	  $(SUDO) apt-get update && \
	  $(SUDO) apt-get install -y --no-install-recommends chromium postgresql; fi

test: lint typecheck layers system-deps
	$(BIN)/pytest

bench: setup
	$(BIN)/python benchmarks/bench_engine.py
	$(BIN)/python benchmarks/bench_hosting.py

bench-can: setup
	$(BIN)/python benchmarks/bench_can.py

bench-fatigue: setup
	$(BIN)/python benchmarks/bench_fatigue.py

# 50 API clients and 20 live streams for 60 s while a paced run is live; fails on any error or
# a missed control deadline during the load (benchmarks/README.md)
bench-load: setup
	$(BIN)/python benchmarks/bench_load.py

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache
