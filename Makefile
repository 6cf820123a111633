# Two entry points, both self-contained on a fresh machine with Python 3.11 and pip:
#   make demo  -> creates .venv, installs seqmotion, runs the main job on the built-in default
#   make test  -> creates .venv, installs seqmotion with test extras, runs ruff and the tests
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint venv clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), sys.version' 2>/dev/null || \
		{ echo "need Python >= 3.11 as $(PYTHON) (or run: make PYTHON=/path/to/python3.11 ...)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch pinned in the same pip command as the rest (CPU build on these machines).
	$(PY) -m pip install -q torch==2.13.0 -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/seqmotion demo --out out

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks

test: $(STAMP) lint
	$(PY) -m pytest -q

clean:
	rm -rf $(VENV) out build *.egg-info src/*.egg-info
