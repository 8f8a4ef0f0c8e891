# Two commands do everything on a fresh machine with Python 3.11: `make demo`, `make test`.
PYTHON ?= python3.11
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed
OUT    ?= results

.PHONY: demo test typecheck lint bench clean

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) on PATH (or make PYTHON=python3)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e ".[test,bench]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/wbc reproduce collision --out $(OUT)

test: $(STAMP)
	$(PY) -m ruff check wbc tests benchmarks examples
	$(PY) -m pytest

# Static types of admittance/, solvers/, controller/ (config in pyproject.toml [tool.mypy]).
typecheck: $(STAMP)
	$(PY) -m mypy

bench: $(STAMP)
	$(VENV)/bin/wbc bench

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .hypothesis
