# The README's two commands: `make demo` and `make test`. Both create the virtual environment
# and install the package on first use, so they work on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
PYTHON ?= python3

.PHONY: demo test test-all lint bench install clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/walkover demo

lint: $(STAMP)
	$(VENV)/bin/ruff check walkover tests benchmarks

test: lint
	$(PY) -m pytest -q -m "not slow"

test-all: lint
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) benchmarks/bench_synthesis.py

clean:
	rm -rf $(VENV) build *.egg-info
