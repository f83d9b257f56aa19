# Duet: `make run` and `make test` work on a fresh machine with Python 3.11 and make.
#
# What builds what (each step keeps what is up to date):
#   make run    runtime dependencies, the laws' compiled functions, experiment A
#   make fmus   + every FMU: Python (FMI 2 and 3) and native C (FMI 2 and 3)
#   make test   + the dev, sweep and replay extras, chromium, ruff and the test suite
# Every C compilation goes through one shared cache (build/cache, controller/ccache.py).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip install --quiet --disable-pip-version-check
# the runtime dependencies (make run), then the extras the tests, sweeps and replay need
RUNTIME := $(VENV)/.runtime-stamp
DEV     := $(VENV)/.dev-stamp
# the suite in parallel (one worker per core; a module's tests stay on one worker, so its
# fixtures are made once) in a shuffled order with a fixed seed (any seed passes:
# make test PYTEST_SEED=N)
PYTEST_SEED ?= 20261221
PYTEST_ARGS ?= -n auto --dist loadscope -p randomly --randomly-seed=$(PYTEST_SEED) --durations=25

.PHONY: setup setup-runtime laws fmus browser run test test-slow bench reproduce lint clean

setup: $(DEV)
setup-runtime: $(RUNTIME)

$(BIN)/python:
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Duet needs Python >= 3.11, found " + sys.version.split()[0]'
	$(PYTHON) -m venv $(VENV)

# (Re)installed whenever pyproject.toml changes.
$(RUNTIME): pyproject.toml | $(BIN)/python
	@echo "setup: installing Duet and its runtime dependencies into $(VENV)"
	$(PIP) -e .
	@touch $@

# One pip call for everything (a second call after the runtime's resolves it all again).
$(DEV): pyproject.toml | $(BIN)/python
	@echo "setup: installing Duet, its dependencies and the dev, sweep and replay extras"
	$(PIP) -e '.[dev,sweep,replay]'
	@touch $(RUNTIME) $@

# The compiled functions the in-process components load, in build/casadi (kept while their
# sources are unchanged; without a C compiler the laws run interpreted).
laws: $(RUNTIME)
	@$(BIN)/python -m fmu.components.build_laws

# FMI 2 and FMI 3 FMUs of every component in build/fmus/fmi2|3, and the native (C) FMUs of
# the controller's laws in build/fmus/native-fmi2|3; an FMU whose sources match the tree is
# kept, and every object comes from the shared cache.
fmus: laws
	$(BIN)/duet build-fmus
	$(BIN)/duet build-fmus --native

# Main job: experiment A in mode mpc_neso_ac on the DART plant, results in runs/ (an earlier
# run there is kept as runs/experiment_a.previous).
run: laws
	@$(BIN)/duet run configs/experiment_a.toml --out runs/experiment_a --overwrite

# Debian's chromium for the real-browser tests of the HTML pages: installed when missing and
# the user is root (as on CI); elsewhere those tests are skipped with the reason.
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	{ if [ "$$(id -u)" = 0 ]; then (apt-get update -qq && apt-get install -y -qq chromium) \
	  >/dev/null 2>&1 || echo "could not install chromium: the browser tests will be skipped"; \
	  else echo "no chromium (apt-get install chromium): the browser tests will be skipped"; fi; }

test: $(DEV) laws browser
	$(BIN)/ruff check .
	@start=$$(date +%s); $(BIN)/python -m pytest -q $(PYTEST_ARGS); rc=$$?; \
	  echo "make test: the suite took $$(( $$(date +%s) - start )) s"; exit $$rc

# Suites too long for CI (pytest -m slow).
test-slow: $(DEV) laws
	$(BIN)/python -m pytest -q -m slow $(PYTEST_ARGS)

bench: $(DEV) fmus
	$(BIN)/python bench/plant.py
	$(BIN)/python bench/controller.py
	$(BIN)/python bench/fmu.py
	$(BIN)/python bench/native_fmu.py
	$(BIN)/python bench/sweep.py
	$(BIN)/python bench/orchestrator.py
	$(BIN)/python bench/closed_loop.py
	$(BIN)/python bench/compile_flags.py

# Both papers' experiments afresh: report/README.md, report/index.html, and the Results
# section of this README (about 10 minutes).
reproduce: $(RUNTIME) laws
	$(BIN)/duet reproduce --out report --readme README.md

lint: $(DEV)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build .pytest_cache .hypothesis .ruff_cache
