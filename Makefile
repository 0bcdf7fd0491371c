# Two commands on a fresh machine: `make demo` and `make test`. Each creates the virtual
# environment if it is missing and installs the project (with its extras) into it first.
# `make check` is the fast loop: the unit tests without notebooks and without the tests
# marked slow (benchmark smoke tests, figure generation, the full demo; tests/conftest.py).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.mr-installed

.PHONY: demo test check bench figures clean

# Reinstall when the packaging changes (an editable install picks up code changes by itself).
$(STAMP): pyproject.toml setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,notebooks]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/mr demo --out out/demo

test: $(STAMP)
	sh tests/window_tools.sh
	MPLBACKEND=Agg $(PY) -m pytest -q -n 2 tests

check: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -q -n 2 -m "not slow" tests

bench: $(STAMP)
	$(PY) bench/run_all.py --out BENCHMARKS.md

figures: $(STAMP)
	$(VENV)/bin/mr figures docs/images

clean:
	rm -rf $(VENV) out .pytest_cache build *.egg-info
