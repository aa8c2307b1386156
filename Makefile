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
# numba compiles the promises' distance kernel once, into its disk cache, here rather than in a test or a node
	$(BIN)/python -c "import chaski_core.dispatch"
	touch $(STAMP)

# ROS 2 Jazzy wheels, the chaski_msgs_py interface package built into the venv, chaski_ros editable
$(ROS_STAMP): $(STAMP) requirements-ros.txt $(MSGS) scripts/build_interfaces.sh scripts/fix_rosidl_exports.py chaski_ros/setup.py
	$(BIN)/pip install --quiet -r requirements-ros.txt
	scripts/build_interfaces.sh $(VENV)
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --config-settings editable_mode=compat -e chaski_ros
	touch $(ROS_STAMP)

install: $(STAMP) $(ROS_STAMP)

lint: install
	$(BIN)/ruff check chaski_core chaski_ros chaski_sim tests scripts bench
	$(BIN)/ruff format --check chaski_core chaski_ros chaski_sim tests scripts bench

typecheck: install
	$(BIN)/mypy

unit: install
	$(BIN)/pytest

test: lint typecheck unit

# The two-arm scenario over DDS: the PyBullet simulator and one agent process per arm (chaski launch).
# DEMO_RATE: sim time per wall time. 2 was clean in 3 of 3 runs; at 4 the simulated arms begin to
# finish outside their windows (the physics steps fall behind the clock), see README "Numbers".
DEMO_RATE ?= 2
DEMO := out/demo
demo: install
	rm -rf $(DEMO) && mkdir -p $(DEMO)
	@start=$$(date +%s); rc=0; \
	$(BIN)/chaski launch plans/barrett_two_arm.yaml --robot sim --rate $(DEMO_RATE) --settle-ms 500 --loss-timeout 10 --out $(DEMO) || rc=$$?; \
	if [ -f $(DEMO)/left.trace.json ]; then cp $(DEMO)/left.trace.json $(DEMO)/trace.json; \
	  $(BIN)/python -m chaski_core.gantt plans/barrett_two_arm.yaml $(DEMO)/trace.json -o $(DEMO)/gantt.png || rc=1; fi; \
	$(BIN)/python -c "import json,sys; r=json.load(open('$(DEMO)/world_check.json')); print(f\"make demo: world check {'passed' if r['ok'] else 'FAILED'}; {r['sim_time']:.1f} s of sim time at {r['rate_achieved']:.2f}x real time (asked {sys.argv[1]}x)\")" $(DEMO_RATE) || rc=1; \
	echo "make demo: $$(( $$(date +%s) - start )) s wall; exit $$rc; files in $(DEMO): $$(ls $(DEMO) | tr '\n' ' ')"; exit $$rc

clean:
	rm -rf $(VENV) build out .mypy_cache .pytest_cache .ruff_cache .hypothesis
