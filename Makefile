# Duet: `make run` and `make test` work on a fresh machine with Python 3.11 and make.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: setup fmus browser run test test-slow bench reproduce lint clean

setup: $(STAMP)

# (Re)create the virtual environment and install the project with its extras whenever
# pyproject.toml changes.
$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Duet needs Python >= 3.11, found " + sys.version.split()[0]'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,sweep]'
	@touch $(STAMP)

# Every law's casadi step functions generated to C and compiled into build/casadi (kept
# while their sources are unchanged; without a C compiler the laws run interpreted).
laws: $(STAMP)
	$(BIN)/python -m fmu.components.build_laws

# FMI 2 and FMI 3 FMUs of every component in build/fmus/, and the native (C) FMUs of the
# controller's laws in build/fmus/native-fmi2|3/; an FMU whose bundled sources
# match the tree is kept, so this is quick when nothing changed.
fmus: laws
	$(BIN)/duet build-fmus
	$(BIN)/duet build-fmus --native

# Main job: experiment A in mode mpc_neso_ac on the DART plant, results in runs/.
run: laws fmus
	$(BIN)/duet run configs/experiment_a.toml --out runs/experiment_a

# Debian's chromium for the real-browser tests of the HTML pages: installed when missing and
# the user is root (as on CI); elsewhere those tests are skipped with the reason.
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	{ if [ "$$(id -u)" = 0 ]; then (apt-get update -qq && apt-get install -y -qq chromium) \
	  >/dev/null 2>&1 || echo "could not install chromium: the browser tests will be skipped"; \
	  else echo "no chromium (apt-get install chromium): the browser tests will be skipped"; fi; }

test: laws fmus browser
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

# Suites too long for CI (pytest -m slow).
test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

bench: laws fmus
	$(BIN)/python bench/plant.py
	$(BIN)/python bench/controller.py
	$(BIN)/python bench/fmu.py
	$(BIN)/python bench/native_fmu.py
	$(BIN)/python bench/sweep.py
	$(BIN)/python bench/orchestrator.py
	$(BIN)/python bench/closed_loop.py

# Both papers' experiments afresh: report/README.md, report/index.html, and the Results
# section of this README (about 10 minutes).
reproduce: $(STAMP)
	$(BIN)/duet reproduce --out report --readme README.md

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build .pytest_cache .hypothesis .ruff_cache
