# heatfleet: one place for the commands the README gives.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: install browser repro tiny test lint resolve bench clean

# Python writes the bytecode of what it imports under make (PYTHONDONTWRITEBYTECODE, set on this
# machine, is emptied for every command below): each module compiles once, when first imported.
# The install imports every heatfleet module, mlflow's tracking store and dvc once, so a stage
# run outside make (`dvc repro` with the variable set) finds them compiled too. (Compiling all
# of site-packages took 46 s here, mostly for parts of torch and ray nothing imports; with no
# bytecode at all every stage process compiled mlflow, torch and dvc again, ~4 s each.)
export PYTHONDONTWRITEBYTECODE :=
WARM := import importlib, pkgutil, heatfleet; \
  [importlib.import_module(m.name) for m in pkgutil.walk_packages(heatfleet.__path__, 'heatfleet.')]; \
  import mlflow.store.tracking.sqlalchemy_store, dvc.cli, dvc.repo

$(BIN)/heatfleet: pyproject.toml constraints.txt requirements-peers.txt
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/pip install -q --no-compile -c constraints.txt -e '.[dev]'
	$(BIN)/pip install -q --no-compile --no-deps -r requirements-peers.txt
	$(BIN)/python -c "$(WARM)"
	touch $@

install: $(BIN)/heatfleet  ## create .venv and install heatfleet with the pinned dependencies

# Stage commands call `python`: the venv's, so put it first on PATH.
RUN := PATH=$(CURDIR)/$(BIN):$$PATH

repro: install  ## run the whole DAG on the default (small) profile
	$(RUN) $(BIN)/dvc repro

tiny: install  ## the whole DAG on the tiny profile in a standalone copy (as CI does), then checks
	bash .ci/tiny

lint: install  ## ruff and mypy (strict on the core packages: pyproject.toml)
	$(BIN)/ruff check .
	$(BIN)/mypy

# Every documented install path resolves against the pins (a dry run: nothing is installed).
EXTRAS := dev cluster
resolve: install
	@for extra in $(EXTRAS); do \
	  out=$$($(BIN)/pip install -q --dry-run -c constraints.txt -e ".[$$extra]" 2>&1) || \
	    { echo "$$out" | grep -v '^WARNING: Location'; exit 1; }; \
	  echo "pip install -e '.[$$extra]' with constraints.txt: resolves"; \
	done

# Headless Chromium for the report's browser test (Debian's packages; needs root or an existing
# install).
browser:  ## install chromium and chromium-driver unless they are there
	@if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then echo "chromium: present"; \
	else apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	  chromium chromium-driver >/dev/null && echo "chromium: installed"; fi

# The integration tests run the tiny DAG through DVC in a standalone copy (.ci/tiny, as
# `make tiny` does) and once more in process, and compare the two runs' outputs byte for byte.
# mypy (~45 s from a clean clone) runs beside the tests: the tiny DAG leaves a core idle much
# of the time. Both must pass.
test: install resolve browser  ## ruff, mypy, resolve the extras, unit and integration tests (the tiny DAG)
	$(BIN)/ruff check .
	@$(BIN)/mypy > .mypy.out 2>&1 & mypy=$$!; \
	HEATFLEET_REQUIRE_BROWSER=1 $(BIN)/python -m pytest --durations=15; tests=$$?; \
	wait $$mypy; typed=$$?; cat .mypy.out; rm -f .mypy.out; \
	[ $$tests -eq 0 ] && [ $$typed -eq 0 ]

bench: install  ## benchmarks -> reports/benchmarks/*.json
	$(BIN)/python benchmarks/heatmap_io.py
	$(BIN)/python benchmarks/rasterize.py
	$(BIN)/python benchmarks/wfc.py
	$(BIN)/python benchmarks/planning.py
	$(BIN)/python benchmarks/gcn.py
	$(BIN)/python benchmarks/simulate.py
	$(BIN)/python benchmarks/forecast.py   # these two read the small profile's data/ (make repro)
	$(BIN)/python benchmarks/rl.py
	$(BIN)/python benchmarks/fleet.py    # after dvc repro fleet_runs rl

clean:
	rm -rf $(VENV) multirun outputs
