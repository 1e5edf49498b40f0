# Two entry points; both set everything up on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@echo "compiling the model once (numba, cached on disk: model/compiled.py, model/precompile.py), about 90 s"
	$(VENV)/bin/regen simulate --duration-s 0.1 > /dev/null
	$(PY) -m model.precompile
	touch $@

# What the interoperability tests read run files and reports with (tests/test_interop_*.py):
# h5dump (HDF5 1.10) and Chromium from the distribution, as root; h5py 3.11 (HDF5 1.14) in a venv of its own.
OLD_H5PY := $(VENV)/old-h5py

$(OLD_H5PY)/.installed: $(VENV)/.installed
	python3 -m venv $(OLD_H5PY)
	$(OLD_H5PY)/bin/python -m pip install --quiet 'h5py==3.11.0'
	touch $@

.PHONY: demo test test-slow bench tools lint
tools: $(OLD_H5PY)/.installed
	@if command -v h5dump >/dev/null && command -v chromium >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq hdf5-tools chromium >/dev/null; \
	else echo "h5dump or chromium missing (not root, or no apt-get): their tests skip; as root: apt-get install hdf5-tools chromium"; fi

demo: $(VENV)/.installed
	$(VENV)/bin/regen demo

test: $(VENV)/.installed tools
	$(VENV)/bin/pytest -q --durations=15

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

test-slow: $(VENV)/.installed tools
	$(VENV)/bin/pytest -q -m slow

PAPER_ARCHIVE ?= out/paper-archive

bench: $(VENV)/.installed
	$(PY) bench/simulate.py
	$(PY) bench/stream.py
	$(PY) bench/report.py $(PAPER_ARCHIVE)
	$(PY) bench/diagnose.py
