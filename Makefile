# Two commands on a fresh machine: `make demo` and `make test`. Each creates the virtual
# environment if it is missing and installs the project (with its extras) into it first.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.mr-installed

.PHONY: demo test bench figures clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,notebooks]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/mr demo --out out/demo

test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -q -n 2 --nbmake tests notebooks

bench: $(STAMP)
	$(PY) bench/run_all.py --out BENCHMARKS.md

figures: $(STAMP)
	$(VENV)/bin/mr figures docs/images

clean:
	rm -rf $(VENV) out .pytest_cache
