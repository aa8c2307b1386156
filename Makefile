# Chaski: `make test` and `make demo` work on a fresh machine (they create .venv themselves).
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
ROS_STAMP := $(VENV)/.installed-ros
MSGS   := $(wildcard chaski_msgs_py/msg/*.msg chaski_msgs_py/action/*.action) chaski_msgs_py/CMakeLists.txt chaski_msgs_py/package.xml

.PHONY: all install test lint typecheck unit demo clean

all: test

$(STAMP): requirements.txt chaski_core/setup.py requirements-sim.txt chaski_sim/setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -r requirements.txt
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --config-settings editable_mode=compat -e chaski_core
	$(BIN)/pip install --quiet -r requirements-sim.txt
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --config-settings editable_mode=compat -e chaski_sim
	touch $(STAMP)

# ROS 2 Jazzy wheels, the chaski_msgs_py interface package built into the venv, chaski_ros editable
$(ROS_STAMP): $(STAMP) requirements-ros.txt $(MSGS) scripts/build_interfaces.sh scripts/fix_rosidl_exports.py chaski_ros/setup.py
	$(BIN)/pip install --quiet -r requirements-ros.txt
	scripts/build_interfaces.sh $(VENV)
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --config-settings editable_mode=compat -e chaski_ros
	touch $(ROS_STAMP)

install: $(STAMP) $(ROS_STAMP)

lint: install
	$(BIN)/ruff check chaski_core chaski_ros tests scripts bench
	$(BIN)/ruff format --check chaski_core chaski_ros tests scripts bench

typecheck: install
	$(BIN)/mypy

unit: install
	$(BIN)/pytest

test: lint typecheck unit

demo: $(STAMP)
	mkdir -p out
	$(BIN)/chaski compile plans/barrett_two_arm.yaml -o out/barrett_two_arm.compiled.json
	$(BIN)/chaski simulate plans/barrett_two_arm.yaml --compiled out/barrett_two_arm.compiled.json --seed 1 --delay-ms 5 --jitter-ms 5

clean:
	rm -rf $(VENV) build out .mypy_cache .pytest_cache .ruff_cache .hypothesis
