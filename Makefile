# Two commands on a fresh machine: `make run` and `make test`.
# Both create .venv and install the project (with its test, robot and sb3 extras) the first time.
PY ?= python3
# pytest-xdist workers for `make test` (one per core of the 2-core machines; files stay whole per worker,
# so module fixtures and the franky cell's fixed loopback port are never shared). TEST_JOBS=0: one process.
TEST_JOBS ?= 2
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test test-long install bench reliability clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,robot,sb3]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/python -m parl.main experiment=quick
	@run=$$(ls -td outputs/runs/*/ | head -1); \
	$(BIN)/python -m parl.report $$run --out $${run}report && \
	echo "outputs: $$run  figures and table: $${run}report/results.md"

# `make test`: everything but the tests marked long (pyproject.toml), under 10 minutes on 2 cores;
# `make test-long`: those (interruption and recovery of real sweeps, the quick bench). CI runs both.
# pytest's exit code 5 (nothing collected) is no failure.
PYTEST = $(BIN)/python -m pytest -q -n $(TEST_JOBS) --dist loadfile --durations=30
test: $(STAMP)
	$(PYTEST) -m "not long" tests; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 0; fi; exit $$rc

test-long: $(STAMP)
	$(PYTEST) -m long tests; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 0; fi; exit $$rc

bench: $(STAMP)
	$(BIN)/python -m parl_bench

# the fault and fuzz suite: every case through the real entry points, docs/reliability.md's table rewritten
reliability: $(STAMP)
	$(BIN)/python scripts/reliability_suite.py

clean:
	rm -rf $(VENV) outputs/*
