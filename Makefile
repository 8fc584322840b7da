# The two README commands. Each creates .venv when missing and installs the project into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= reproduce-out
# pytest workers (pytest-xdist): one per core of the 2-core machines it is sized for
TEST_WORKERS ?= 2
PYTEST := $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

.PHONY: test test-fast reproduce lint bench clean openfoam validate-cfd

$(BIN)/activate:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/activate pyproject.toml
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/foldwing warmup
	touch $@

test: $(VENV)/.installed
	$(BIN)/ruff check .
	$(PYTEST)

test-fast: $(VENV)/.installed
	$(BIN)/ruff check .
	$(PYTEST) -m "not slow"

reproduce: $(VENV)/.installed
	$(BIN)/foldwing reproduce --out $(OUT)

bench: $(VENV)/.installed
	$(BIN)/python bench/dynamics.py
	$(BIN)/python bench/aero.py
	$(BIN)/python bench/sweep.py
	$(BIN)/python bench/surrogate.py
	$(BIN)/python bench/mintorque.py
	$(BIN)/python bench/batch.py

# OpenFOAM v1912 from Debian's packages (root, or sudo), for `foldwing cfd run` and its tests
openfoam:
	@command -v simpleFoam > /dev/null && echo "OpenFOAM is installed: $$(command -v simpleFoam)" || { \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q openfoam \
	  || { $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q openfoam; }; }

# OpenFOAM qualified against flat-plate data, then the paper wing (hours on 2 cores;
# resumable: finished runs are collected, not rerun): validation/openfoam/{benchmarks,qualified}/
validate-cfd: $(VENV)/.installed openfoam
	$(BIN)/foldwing validate-aero --benchmarks --out validation/openfoam/benchmarks
	$(BIN)/foldwing validate-aero --out validation/openfoam/qualified

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache build dist
