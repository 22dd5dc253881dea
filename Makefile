# Everything runs in a project-local virtualenv, made on first use from pyproject.toml.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed-stamp

.PHONY: run test matrix bench docs sample-data clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

## make run: set up, then estimate the speed in a bundled sample capture
run: $(STAMP)
	$(BIN)/encspeed estimate sample_data/capture_5V.mat --pul 160 --dt 1ms

## make test: set up, then the test suite (on every core) and the regression run on sample_data/
test: $(STAMP)
	$(BIN)/python -m compileall -q encspeed_cli  # bytecode for its ~200 subprocesses
	$(BIN)/python -m pytest -q -n auto --dist loadgroup
	$(BIN)/encspeed regress sample_data

## make matrix: the suite on the lowest direct versions (Python 3.10) and the newest (3.11, 3.13)
matrix:
	.ci/matrix

## make sample-data: remake sample_data/ with the commands its README lists
sample-data: $(STAMP)
	grep '^encspeed simulate' sample_data/README.md | while read -r line; do $(BIN)/$$line || exit 1; done

## make docs: rerun every example of README.md and docs/*.md into them, and redraw docs/*.png
docs: $(STAMP)
	$(BIN)/python tests/test_docs.py --update
	$(BIN)/encspeed estimate sample_data/capture_24V.mat --pul 160 --dt 1ms -k 40 \
	    --method fixed-time,sync-upper,sync-lower,sync-harmonic,mt \
	    --plot docs/estimate_24V_k40.png --force > /dev/null
	$(BIN)/encspeed sweep sample_data --pul 160 --dt 1ms -k 1 \
	    --plot docs/fig11_dt1ms_k1.png --force > /dev/null
	$(BIN)/encspeed sweep sample_data --pul 160 --dt 1ms -k 40 \
	    --plot docs/fig11_dt1ms_k40.png --force > /dev/null
	$(BIN)/encspeed sweep sample_data --pul 160 --dt 1ms,10ms,100ms -k 1 \
	    --method fixed-time,sync-harmonic,mt,s-method --plot-layout methods \
	    --plot docs/fig11_methods.png --force > /dev/null
	$(BIN)/encspeed bounds --accel --pul 160 --dt 1ms --speeds 2:25 \
	    --plot docs/accel_dt1ms.png --force > /dev/null
	$(BIN)/encspeed info sample_data/capture_7V.h5 --pul 160 --plot docs/info_7V.png --force \
	    > /dev/null
	$(BIN)/encspeed estimate tests/data/tachorpm/test_input.csv --pul 1 --dt 10ms --units rpm \
	    --method period,mt,sync-harmonic --plot docs/estimate_tachorpm.png --force > /dev/null
	$(BIN)/encspeed estimate tests/data/sigrok/smoothieware/smoothieware.sr --pul 80 --dt 10ms \
	    --channel 3 --method fixed-time,period,sync-harmonic,mt --segments auto \
	    --plot docs/estimate_smoothieware.png --force > /dev/null
	$(BIN)/encspeed estimate \
	    tests/data/sigrok/avago_adns_2051/avago_adns_2051_move_mouse_left_right.sr \
	    --quadrature x4 --pul 100 --dt 10ms --method sync-harmonic,mt,period \
	    --plot docs/estimate_mouse.png --force > /dev/null
	$(BIN)/encspeed estimate tests/data/sigrok/grbl_cnc/grbl_cnc_2.sr --pul 80 --dt 10ms \
	    --method mt,period,sync-harmonic --segments auto --plot docs/estimate_grbl.png \
	    --force > /dev/null

## make bench: speed and memory measurements (long; not part of the tests)
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev,bench]'
	$(BIN)/python -m compileall -q encspeed_cli  # as an installed package has its bytecode
	$(BIN)/python bench/bench.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
