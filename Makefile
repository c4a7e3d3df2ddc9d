# Quick start:  make demo   (install, run the default case)
#               make test   (install, run the tests; what CI runs)
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: demo test test-full validate validate-full bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[test,peers,study]'
	touch $@

demo: $(VENV)/.installed
	$(BIN)/towline simulate

test: $(VENV)/.installed
	$(BIN)/python -m pytest -q -m "not slow"

test-full: $(VENV)/.installed
	$(BIN)/python -m pytest -q

validate: $(VENV)/.installed
	$(BIN)/towline validate

validate-full: $(VENV)/.installed
	$(BIN)/towline validate --full

bench: $(VENV)/.installed
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache
