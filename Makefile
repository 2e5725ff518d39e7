# amb-codegen: the two commands of the README are `make build` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
OUT    ?= build/amb
STAMP   = $(VENV)/.installed

.PHONY: build test bench lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,report]'
	touch $@

## build: install if needed, design + verify the embedded default, write $(OUT)
build: $(STAMP)
	$(BIN)/amb-codegen build -o $(OUT)

## test: install if needed and run every test
test: $(STAMP)
	$(BIN)/python -m pytest

## bench: design/verification timing and the generated C's cost (prints figures): host
## instructions (callgrind) and the cycles of one amb_step per mode on simavr (16-bit int)
bench: $(STAMP)
	$(BIN)/python bench/bench_design.py
	$(BIN)/python bench/bench_c.py
	$(BIN)/python bench/bench_avr.py

lint: $(STAMP)
	$(BIN)/ruff check amb_codegen tests bench rigs
	$(BIN)/ruff format --check amb_codegen tests bench rigs
	$(BIN)/mypy

clean:
	rm -rf build dist *.egg-info .pytest_cache .mypy_cache .ruff_cache
