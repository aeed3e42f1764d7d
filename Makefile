# Quick start on a fresh Debian machine with Python 3.11:  make demo  and  make test.
# Both create (or reuse) .venv and install everything into it, ROS 2 Kilted wheels included.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.steertune-installed
RUN    := PYTHONPATH=$(CURDIR) tools/netns-exec
PYTEST_ARGS ?=
DEMO_ARGS   ?=

.PHONY: demo test test-fast lint bench venv clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements-dev.txt
	touch $@

# Autotune the built-in simulated vehicle (virtual CAN bus, simulated time).
demo: $(STAMP)
	$(RUN) $(BIN)/python -m steertune_ros.autotune $(DEMO_ARGS)

# The whole suite: unit tests, node tests and end-to-end runs of the node stack, in parallel
# workers (TEST_JOBS=1 for one process).
TEST_JOBS ?= auto
test: $(STAMP)
	$(RUN) $(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadfile $(PYTEST_ARGS)

# Unit tests only (no rclpy; about 2 minutes).
test-fast: $(STAMP)
	$(RUN) $(BIN)/python -m pytest -m "not ros and not slow" $(PYTEST_ARGS)

# pyflakes and pycodestyle over the tree (rules in ruff.toml).
lint: $(STAMP)
	$(BIN)/ruff check .

# Benchmarks and thesis reproductions, written to docs/benchmarks.md with their command, date,
# revision, machine and load (about two and a half hours in all: the identification robustness
# bench alone runs 1000 identifications). BENCHMARKS="adrc_step autotune" runs some and keeps
# the others.
BENCHMARKS ?=
bench: $(STAMP)
	$(RUN) $(BIN)/python tools/run_benchmarks $(BENCHMARKS)

clean:
	rm -rf build install log runs .pytest_cache
