# Chaski: `make test` and `make demo` work on a fresh machine (they create .venv themselves).
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: all install test lint typecheck unit demo clean

all: test

$(STAMP): requirements.txt chaski_core/setup.py requirements-sim.txt chaski_sim/setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -r requirements.txt
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --config-settings editable_mode=compat -e chaski_core
	$(BIN)/pip install --quiet -r requirements-sim.txt
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --config-settings editable_mode=compat -e chaski_sim
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check chaski_core tests scripts
	$(BIN)/ruff format --check chaski_core tests scripts

typecheck: $(STAMP)
	$(BIN)/mypy

unit: $(STAMP)
	$(BIN)/pytest

test: lint typecheck unit

demo: $(STAMP)
	mkdir -p out
	$(BIN)/chaski compile plans/barrett_two_arm.yaml -o out/barrett_two_arm.compiled.json
	$(BIN)/chaski simulate plans/barrett_two_arm.yaml --compiled out/barrett_two_arm.compiled.json --seed 1 --delay-ms 5 --jitter-ms 5

clean:
	rm -rf $(VENV) out .mypy_cache .pytest_cache .ruff_cache .hypothesis
