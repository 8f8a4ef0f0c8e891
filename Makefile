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

test: $(STAMP)
	$(PY) -m ruff check wbc tests benchmarks examples
	$(PY) -m ruff format --check wbc tests benchmarks examples
	$(PY) -m mypy
	$(PY) -m pytest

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
