# Everything runs in a project-local virtualenv, made on first use from pyproject.toml.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed-stamp

.PHONY: run test bench sample-data clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

## make run: set up, then estimate the speed in a bundled sample capture
run: $(STAMP)
	$(BIN)/encspeed estimate sample_data/capture_5V.mat --pul 160 --dt 1ms

## make test: set up, then the test suite and the regression run on sample_data/
test: $(STAMP)
	$(BIN)/python -m pytest -q
	$(BIN)/encspeed regress sample_data

## make sample-data: remake sample_data/ with the commands its README lists
sample-data: $(STAMP)
	grep '^encspeed simulate' sample_data/README.md | while read -r line; do $(BIN)/$$line || exit 1; done

## make bench: speed and memory measurements (long; not part of the tests)
bench: $(STAMP)
	$(BIN)/python bench/bench.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
