# Two commands do everything on a fresh machine with Python 3.11: `make demo`, `make test`.
PYTHON ?= python3.11
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed
OUT    ?= results
# The exact versions the tests run with; pyproject.toml itself only declares ranges.
CONSTRAINTS = constraints.txt
EXTRAS      = qp,viz,sim,bench,test,docs

.PHONY: demo test typecheck lint bench docs clean

# The compiled core (CMakeLists.txt, src/wbc_core/) is built by the install: a change to its
# sources reinstalls (an editable install rebuilds Python files live, not C++).
CORE_SOURCES = CMakeLists.txt $(wildcard src/wbc_core/*)

$(STAMP): pyproject.toml $(CONSTRAINTS) $(CORE_SOURCES)
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) on PATH (or make PYTHON=python3)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -c $(CONSTRAINTS) -e ".[$(EXTRAS)]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/wbc reproduce collision --out $(OUT)

# The tests whose controllers run differently on the compiled core, run a second time on it
# (tests/conftest.py: `--backend compiled` makes it ControllerConfig's default backend): the
# controller, admittance, safety and scenario units and the closed loops through
# UnifiedController, on the Pinocchio plant only (the controller is the same on MuJoCo). The
# core's own differential tests (tests/unit/compiled) already compare the backends in the
# first run. With CI=true a missing core fails the second run instead of skipping it.
BACKEND_TESTS = tests/unit/controller tests/unit/admittance tests/unit/safety \
    tests/unit/scenarios tests/unit/solvers/test_priority_property.py \
    tests/unit/solvers/test_solvers_priority.py tests/unit/simulation/test_plant_interface.py \
    tests/unit/test_errors.py tests/integration/test_contact_safety_loops.py \
    tests/integration/test_panda_collision_scenario.py tests/integration/test_contact1d_scenario.py \
    tests/integration/test_closed_loop_stiff_surfaces.py \
    tests/integration/test_human_stiffness_in_the_tick.py \
    tests/integration/test_robustness_limits.py tests/integration/test_robustness_singularities.py \
    tests/integration/test_robustness_threads_reset.py \
    tests/integration/test_robustness_validation.py \
    tests/integration/test_robustness_solver_failures.py tests/integration/test_reflexes.py \
    tests/integration/test_surface_stiffness.py

test: $(STAMP)
	$(PY) -m ruff check wbc tests benchmarks examples
	$(PY) -m ruff format --check wbc tests benchmarks examples
	$(PY) -m mypy
	$(PY) -m pytest
	$(PY) -m pytest --backend compiled -k "not mujoco" $(BACKEND_TESTS)

# Static types of admittance/, solvers/, controller/ (config in pyproject.toml [tool.mypy]);
# also part of `make test`.
typecheck: $(STAMP)
	$(PY) -m mypy

bench: $(STAMP)
	$(VENV)/bin/wbc bench

# The API reference from the docstrings; --strict turns every warning into an error.
docs: $(STAMP)
	$(VENV)/bin/mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) $(OUT) site .pytest_cache .hypothesis .mypy_cache
