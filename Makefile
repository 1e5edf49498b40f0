# Two entry points; both set everything up on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@

.PHONY: demo test test-slow bench lint
demo: $(VENV)/.installed
	$(VENV)/bin/regen demo

test: $(VENV)/.installed
	$(VENV)/bin/pytest -q

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

test-slow: $(VENV)/.installed
	$(VENV)/bin/pytest -q -m slow

PAPER_ARCHIVE ?= out/paper-archive

bench: $(VENV)/.installed
	$(PY) bench/simulate.py
	$(PY) bench/stream.py
	$(PY) bench/report.py $(PAPER_ARCHIVE)
	$(PY) bench/diagnose.py
