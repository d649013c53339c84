# cranegen — every target installs what it needs first (a virtual environment in .venv).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-test
# Compiled libraries live inside the project's .venv, not in a cache of the
# machine's (~/.cache): what a run or a test finds there, the repository made.
export CRANEGEN_CACHE ?= $(CURDIR)/$(VENV)/cranegen-cache

.PHONY: install report antisway test test-fast audit build check architecture bench ci-time bench-sweep calibrate convergence fmu-harness clean

# The tests include the MuJoCo peer's (mass-matrix agreement), so they install
# the optional `bench` extra too.
# --no-compile: byte-compiling every installed module is half the install (14 of 26 s);
# the modules a run imports are compiled on their first import instead.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -e ".[test,bench]"
	touch $(STAMP)

install: $(STAMP)

## the paper's study on the built-in default scenario: tables and figures in results/
report: $(STAMP)
	$(BIN)/cranegen report -o results

## the committed anti-sway study (docs/antisway/, docs/antisway.md): every phase, `optimized` on lumped and
## `robust` over lumped, sphere and box, with sensitivity curves (a robust design per phase: 7 min on 2 cores);
## the same designed inside the cycle, each phase from where the earlier ones leave the crane (cycle/, 5 min);
## lifting with wider drive limits (lifting-limits/, 3.5 min).
## docs/antisway/small/ is the small one a test compares with a fresh run (lowering on lumped, a minute)
antisway: $(STAMP)
	$(BIN)/cranegen optimize lowering --evaluate lumped --sensitivity 0 -o docs/antisway/small
	$(BIN)/cranegen optimize all --design lumped,sphere,box -o docs/antisway
	$(BIN)/cranegen optimize all --design lumped,sphere,box --phase-start cycle -o docs/antisway/cycle
	$(BIN)/cranegen optimize lifting --design lumped,sphere,box --scenario examples/antisway-limits.toml \
	  -o docs/antisway/lifting-limits

# Test processes (pytest-xdist): one per core; a file's tests stay in one process, so
# its module fixtures (a model built, a study run) are made once.
TEST_WORKERS ?= auto

## the test suite (compiles the generated C on first use); the physics-grade audits are `make audit`
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not audit"

## the physics-grade audits and long end-to-end studies (energy balance, swing periods, example machines,
## byte-identical rebuilds, the robustness, calibration and anti-sway studies); CI runs them after `make test`
audit: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m audit

## the fast loop: no compiling, no full work cycles
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not slow and not audit"

## regenerate generated/ from the model
build: $(STAMP)
	$(BIN)/cranegen build

## rewrite the module table of docs/architecture.md from the files (tests/test_architecture.py checks it)
architecture: $(STAMP)
	$(BIN)/python tests/architecture_tree.py --write

## fail if generated/ differs from a fresh build (what CI runs)
check: $(STAMP)
	$(BIN)/cranegen build --check

## speed, side by side with MuJoCo (a few minutes): bench/results.json; CI's wall time is `make ci-time`;
## BENCH_FLAGS=--box-steps: only the box step, rigid and with booms in 4 and 8 parts (bench/box_steps.json);
## BENCH_FLAGS=--driven: only `simulate box` with its law beside `--drives` runs, medians and ratios (bench/driven.json)
## BENCH_FLAGS=--fmu: only the box FMU's step (portable, native) beside the engine's, and each FMU on the wall clock (bench/fmu.json)
bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py $(BENCH_FLAGS)

## the wall time of CI (.ci/run: install, make test, make audit, build --check) on a fresh clone of HEAD,
## 20 minutes and more on 2 cores: bench/ci_time.json
ci-time: $(STAMP)
	$(BIN)/python benchmarks/ci_time.py

## sweep speed: runs/s with 1 and 2 workers, scaling, overhead (bench/sweep.json); BENCH_FLAGS=--large adds client RSS over 2,000 runs
bench-sweep: $(STAMP)
	$(BIN)/python benchmarks/bench_sweep.py $(BENCH_FLAGS)

## the cycle fitted to the paper's 30 lumped-mass numbers (docs/calibration.md; resumable): results/calibration/
calibrate: $(STAMP)
	$(BIN)/cranegen calibrate --emphasis E_max=12 -o results/calibration --write-model results/calibration/paper-crane-calibrated.toml

convergence: $(STAMP)
	$(BIN)/cranegen convergence box

## the FMU real-time harness (benchmarks/fmu_harness.c): the box FMU as shipped (portable; FMU_FLAGS=--native
## for this CPU's build) stepped on the wall clock at 1 ms communication steps, its real-time factor and worst
## step latency (bench/fmu_harness.json; docs/fmu.md); HARNESS_MODE=rt: real-time scheduling where allowed
FMU_FLAGS ?=
fmu-harness: $(STAMP)
	mkdir -p bench/fmu-box
	$(CC) -O2 -o bench/fmu_harness benchmarks/fmu_harness.c -ldl
	$(BIN)/cranegen fmu box $(FMU_FLAGS) -o bench/box.fmu
	cd bench/fmu-box && rm -rf ./* && unzip -q ../box.fmu
	bench/fmu_harness bench/fmu-box 10 0.001 $(HARNESS_MODE) | tee bench/fmu_harness.json

clean:
	rm -rf results bench .pytest_cache
