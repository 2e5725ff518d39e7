# amb-codegen: the two commands of the README are `make build` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
OUT    ?= build/amb
# two installs: `build` needs the runtime only; test, bench and lint also the test tools and ROSS
RUN_STAMP  = $(VENV)/.installed-run
TEST_STAMP = $(VENV)/.installed-test

.PHONY: build test bench lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(RUN_STAMP): pyproject.toml setup.cfg | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $@

# the tests also install the optional extra `ross` (ROSS, for `amb-codegen bending`'s tests)
$(TEST_STAMP): $(RUN_STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,ross]'
	touch $@

## build: install the runtime if needed, design + verify the embedded default, write $(OUT)
build: $(RUN_STAMP)
	$(BIN)/amb-codegen build -o $(OUT)

## test: install with the test tools if needed and run every test, in parallel on every core
## (pytest-xdist; JOBS=0 runs them in this one process)
JOBS ?= auto
test: $(TEST_STAMP)
	$(BIN)/python -m pytest -n $(JOBS) --dist worksteal

## bench: design/verification timing and the generated C's cost (prints figures): host
## instructions (callgrind) and the cycles of one amb_step per mode on simavr (16-bit int);
## last, the test suite's wall time and its ten slowest tests
bench: $(TEST_STAMP)
	$(BIN)/python bench/bench_floor.py
	$(BIN)/python bench/bench_design.py
	$(BIN)/python bench/bench_tolerance.py
	$(BIN)/python bench/bench_c.py
	$(BIN)/python bench/bench_avr.py
	$(BIN)/python bench/bench_suite.py

lint: $(TEST_STAMP)
	$(BIN)/ruff check amb_codegen tests bench rigs
	$(BIN)/ruff format --check amb_codegen tests bench rigs
	$(BIN)/mypy

clean:
	rm -rf build dist *.egg-info .setuptools-build .pytest_cache .mypy_cache .ruff_cache
