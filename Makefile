# Visible Touch for ROS 2: the two commands a newcomer runs are `make demo` and `make test`.
# Everything installs into virtualenvs inside the checkout; nothing touches the system Python.

PYTHON ?= python3
VENV := .venv
VENV126 := .venv-numpy126
PACKAGES := vt_msgs_py vt_runtime vt_sensor_driver vt_overlay vt_policy_bridge vt_sim vt_dataset vt_pad_mold
PACKAGES126 := vt_msgs_py vt_runtime vt_overlay
# The message, kinematics and overlay tests, repeated on numpy 1.26 (the robot's numpy).
# the graph-wiring test needs every package's nodes, which only the numpy-2 venv installs
TESTS126 := src/vt_msgs_py/test src/vt_overlay/test --ignore=src/vt_overlay/test/test_graph_topics.py
PYTEST_ARGS ?=
export MUJOCO_GL ?= egl

.PHONY: help venv venv126 demo test test-numpy2 test-numpy126 lint bench sample lerobot-check clean

help:
	@echo "make demo   - set up and run the main job on the embedded default"
	@echo "make test   - set up, lint and run the whole test suite (numpy 2, then numpy 1.26)"
	@echo "make bench  - run the benchmarks in benchmarks/"
	@echo "make sample - regenerate the sample recording under data/sample"
	@echo "make lerobot-check - export data/sample and load it with real LeRobot 0.3.3 (v2.1; ~6 GB venv)"

$(VENV)/.stamp: requirements/numpy2.txt requirements/openpi.txt $(wildcard src/*/setup.py)
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip setuptools==84.2.1 wheel==0.48.0
	$(VENV)/bin/pip install --quiet -r requirements/numpy2.txt
	$(VENV)/bin/pip install --quiet --no-deps -r requirements/openpi.txt
	$(VENV)/bin/pip install --quiet --no-deps --no-build-isolation $(addprefix -e src/,$(PACKAGES))
	touch $@

$(VENV126)/.stamp: requirements/numpy126.txt $(wildcard src/*/setup.py)
	$(PYTHON) -m venv $(VENV126)
	$(VENV126)/bin/pip install --quiet --upgrade pip setuptools==84.2.1 wheel==0.48.0
	$(VENV126)/bin/pip install --quiet -r requirements/numpy126.txt
	$(VENV126)/bin/pip install --quiet --no-deps --no-build-isolation $(addprefix -e src/,$(PACKAGES126))
	touch $@

venv: $(VENV)/.stamp
venv126: $(VENV126)/.stamp

demo: venv
	$(VENV)/bin/python -m vt_sim.demo

lint: venv
	$(VENV)/bin/ruff check src tests benchmarks scripts

test-numpy2: venv
	$(VENV)/bin/python -m pytest $(PYTEST_ARGS)

test-numpy126: venv126
	$(VENV126)/bin/python -m pytest -p no:cacheprovider $(PYTEST_ARGS) $(TESTS126)

test: lint test-numpy2 test-numpy126

bench: venv
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(VENV)/bin/python $$b || exit 1; done

sample: venv
	$(VENV)/bin/python scripts/make_sample_recording.py -o data/sample --force

# Not part of `make test`: a 5.7 GB torch + LeRobot venv (about 2 minutes cold), see requirements/lerobot.txt.
lerobot-check: venv
	bash scripts/lerobot_check.sh .venv-lerobot

clean:
	rm -rf $(VENV) $(VENV126) .venv-lerobot out .pytest_cache
