# All set-up lives here: a fresh clone needs only `make reproduce` or `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed-stamp

.PHONY: test reproduce lint bench docs clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[dev,docs,fmi,control,solvers,campaign]"
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2   # two workers: the machines have 2 cores

reproduce: $(STAMP)
	$(BIN)/fuzzysmc reproduce examples/paper.toml --out results

docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "documentation: docs/_build/html/index.html"

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_design.py
	$(BIN)/python benchmarks/bench_sim.py

clean:
	rm -rf $(VENV) results .pytest_cache docs/_build docs/_generated
