# Two commands do all the set-up on a fresh machine:
#   make demo   -- the corridor comparison (table, figures, JSON in results/corridor)
#   make test   -- the whole test suite (exercises, notebooks and docs included)
# Both create .venv when missing, with the first of python3.11, python3.10, python3.12,
# python3.13, python3 on PATH (or PYTHON=/path/to/python). probrob runs on CPython 3.10-3.13;
# PyBullet 3.2.7 (the `sim` extra) has wheels for 3.10 and 3.11 and is built from source
# (a C++ compiler, about 10 minutes) on 3.12 and 3.13.

# (a candidate must run: a pyenv shim exists for versions that pyenv has but has not selected)
PYTHON ?= $(shell for p in python3.11 python3.10 python3.12 python3.13 python3; do command -v $$p >/dev/null 2>&1 && $$p -c 'import venv' >/dev/null 2>&1 && { command -v $$p; break; }; done)
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.probrob-installed
EXTRAS ?= sim,test,docs,notebooks,dask
RUNS   ?= 20
OUT    ?= results/corridor

.PHONY: demo test test-quick docs bench clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if (3, 10) <= sys.version_info[:2] <= (3, 13) else "probrob needs CPython 3.10 to 3.13; set PYTHON=/path/to/python3.11")'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[$(EXTRAS)]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/probrob compare corridor --runs $(RUNS) --jobs 2 --out $(OUT) --json $(OUT)/results.json

# The suite runs in WORKERS processes (pytest-xdist, the test extra), one test file per
# worker at a time (module fixtures are built once); WORKERS=0 runs it in this process.
WORKERS ?= 2
PYTEST  := $(BIN)/python -m pytest -q -n $(WORKERS) --dist loadfile

test: $(STAMP)
	$(PYTEST)

# The quick job on another Python, without PyBullet (CI runs it on 3.12):
#   make test-quick PYTHON=python3.12 VENV=.venv-py3.12 EXTRAS=test
# (the kernels of every lecture, the recordings, every exercise's reference and the notebooks
# on the shipped recordings: what differs between Pythons; the rest runs in `make test`)
QUICK_TESTS ?= tests/core tests/geometry tests/corridor tests/localization tests/tracking \
	tests/arm tests/cooperative tests/recordings tests/testing/test_exercises.py::test_reference_passes \
	tests/test_notebooks.py
test-quick: $(STAMP)
	$(PYTEST) $(QUICK_TESTS)

docs: $(STAMP)
	$(BIN)/sphinx-build -W -b html docs docs/_build/html

bench: $(STAMP)
	$(BIN)/probrob bench --json results/bench.json

clean:
	rm -rf $(VENV) .venv-py3.* results docs/_build
