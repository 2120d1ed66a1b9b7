# fql: two commands do everything on a fresh machine: `make reproduce` and `make test`.
# Both create .venv from environment.txt when it is missing or older than environment.txt.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.fql-installed
export RERUN_ANALYTICS := false
export MPLBACKEND := Agg
export PYTHONHASHSEED := 0
export PATH := $(CURDIR)/$(VENV)/bin:$(PATH)

.PHONY: venv reproduce test lint bench lab view view-web

$(STAMP): environment.txt
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -c "import site, pathlib; pathlib.Path(site.getsitepackages()[0], 'fql-repo.pth').write_text('$(CURDIR)\n')"
	touch $@

venv: $(STAMP)

## make reproduce [QUICK=1] [ONLY="03_table1 ..."] [ARGS='-p NAME VALUE --force ...']: run every
## notebook that is out of date (all of notebooks/*.ipynb, in name order), then write the report.
reproduce: venv
	$(PY) -m fql.pipeline.reproduce $(if $(QUICK),--quick,) $(if $(ONLY),--only $(ONLY),) $(ARGS)

## make test: lint, the whole test suite, then the quick reproduction.
test: venv lint
	$(PY) -m pytest -q
	$(MAKE) reproduce QUICK=1

lint: venv
	$(VENV)/bin/ruff check fql tests bench

## make bench: throughput and latency figures (not a test).
bench: venv
	$(PY) bench/bench.py
	@if [ -f bench/bench_baselines.py ]; then $(PY) bench/bench_baselines.py; fi

## make lab: open the notebooks in JupyterLab.
lab: venv
	$(VENV)/bin/jupyter lab notebooks

## make view [QUICK=1]: open the rerun recordings in the native viewer; make view-web: in the browser.
view: venv
	$(VENV)/bin/rerun $(if $(QUICK),results/quick,results)/rerun/*.rrd

view-web: venv
	$(VENV)/bin/rerun --web-viewer $(if $(QUICK),results/quick,results)/rerun/*.rrd
