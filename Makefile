# All set-up lives here: a fresh clone needs only `make reproduce` or `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed-stamp

.PHONY: test reproduce lint bench clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[dev,control,solvers,campaign]"
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

# Until `fuzzysmc reproduce` lands: the model, both designs and the paper's simulation.
reproduce: $(STAMP)
	$(BIN)/fuzzysmc model examples/paper.toml
	-$(BIN)/fuzzysmc design examples/paper.toml --method paper
	$(BIN)/fuzzysmc design examples/paper.toml --method corrected --save results/design.json
	$(BIN)/fuzzysmc simulate examples/paper.toml --design results/design.json --out results --csv

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_design.py
	$(BIN)/python benchmarks/bench_sim.py

clean:
	rm -rf $(VENV) results .pytest_cache
