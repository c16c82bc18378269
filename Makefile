# The README's two commands: `make demo` and `make test`. Both create the virtual environment
# and install the package on first use, so they work on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
PYTHON ?= python3

.PHONY: demo test test-all test-min lint bench install clean

# uv installs in parallel: 33 s against pip's 79 s on a fresh machine with no download cache. The bytecode is
# compiled at install (10 s), else the first test processes all compile the same modules at once (+80 s of tests)
# Then IPOPT's derivatives of synth's two default NLPs are compiled once (about 40 s), so that every synth loads
# them in milliseconds instead of deriving them (README: "Built NLPs are kept on disk"); where that cannot be done
# (no C compiler, cache off) synth derives them in each run, as without this step
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet uv
	$(VENV)/bin/uv pip install --quiet --compile-bytecode --python $(PY) -e '.[dev]'
	$(VENV)/bin/walkover cache build || echo "walkover cache build did not compile (above): synth derives IPOPT's derivatives in each run"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/walkover demo

lint: $(STAMP)
	$(VENV)/bin/ruff check walkover tests benchmarks examples tools

# pytest-xdist runs the tests in one process per core (the suite is CPU-bound: 2 cores halve it)
test: lint
	$(PY) -m pytest -q -n auto --dist worksteal -m "not slow"

test-all: lint
	$(PY) -m pytest -q -n auto --dist worksteal

# Every declared dependency at its floor (uv's lowest-direct resolution), installed as a wheel (not editable)
# in its own environment, then a quick subset of the tests against that install.
MINENV ?= .venv-min
test-min:
	rm -rf $(MINENV)
	$(PYTHON) -m venv $(MINENV)
	$(MINENV)/bin/python -m pip install --quiet uv
	$(MINENV)/bin/uv pip install --quiet --python $(MINENV)/bin/python --resolution lowest-direct .
	$(MINENV)/bin/uv pip install --quiet --python $(MINENV)/bin/python pytest
	$(MINENV)/bin/pytest -q -p no:cacheprovider -m "not slow" tests/test_model.py tests/test_vcg.py \
		tests/test_reduced.py tests/test_synthesis.py tests/test_gait_file.py tests/test_layers.py
	$(MINENV)/bin/pytest -q -p no:cacheprovider -m "not slow" tests/test_bipeds.py \
		-k "derived or swapping or plastic or generic or revolution"

bench: $(STAMP)
	$(PY) benchmarks/bench_synthesis.py

clean:
	rm -rf $(VENV) $(MINENV) build *.egg-info
