# amb-codegen: the two commands of the README are `make build` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
OUT    ?= build/amb
# two installs: `build` needs the runtime only; test, bench and lint also the test tools and ROSS
RUN_STAMP  = $(VENV)/.installed-run
TEST_STAMP = $(VENV)/.installed-test
# what the tests install: the test tools and the optional extra `ross`
TEST_EXTRAS = .[test,ross]

.PHONY: build test bench lint clean

# The installer: uv (from PyPI) where it can be had — it resolves, downloads and installs in
# parallel: a fresh clone's installs, the ROSS extra included, took 50 s against about 7 min
# with pip on the 2-core machine, both under load — else pip.
INSTALL = if $(BIN)/python -m uv --version >/dev/null 2>&1; \
	then $(BIN)/python -m uv pip install --quiet --python $(BIN)/python $(1); \
	else $(BIN)/python -m pip install --quiet $(1); fi

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet uv || echo "uv not available: installing with pip"

$(RUN_STAMP): pyproject.toml setup.cfg | $(BIN)/python
	$(call INSTALL,-e .)
	touch $@

# the tests also install the optional extra `ross` (ROSS, for `amb-codegen bending`'s tests)
$(TEST_STAMP): $(RUN_STAMP)
	$(call INSTALL,-e '$(TEST_EXTRAS)')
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
