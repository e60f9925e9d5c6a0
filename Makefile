# vsrc — every command a user or CI needs. `make test` is the README's test command.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
HEADLESS := SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy MPLBACKEND=Agg
OUT    ?= out

.PHONY: install check test lint format study study-rl calibrate lockbox overshoot baselines vehicles sensitivity demo bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks experiments
	$(BIN)/ruff format --check src tests benchmarks experiments
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff format src tests benchmarks experiments
	$(BIN)/ruff check --fix src tests benchmarks experiments

# pytest-xdist workers: auto = one per core. PYTEST_WORKERS=0 runs in one process
# (for a debugger); numba's on-disk cache is shared by the workers
# (docs/performance.md, "numba's cache with several workers").
PYTEST_WORKERS ?= auto

# The fast tier: lint and every test not marked slow, in parallel (~1 min here).
check: lint
	$(HEADLESS) $(BIN)/python -m pytest -m "not slow" -n $(PYTEST_WORKERS)

# The whole suite, slow tests included: what CI and the README run.
test: lint
	$(HEADLESS) $(BIN)/python -m pytest -n $(PYTEST_WORKERS)

# The main job: the paper's 15-subject study with synthetic pilots, and its report.
study: $(STAMP)
	$(HEADLESS) $(BIN)/vsrc study simulate --subjects 15 --seed 0 --out $(OUT)/study
	$(HEADLESS) $(BIN)/vsrc study analyze $(OUT)/study
	@echo "The report is at $(OUT)/study/report/report.html"

# Beyond the paper: the same study with the rate-limited R3 (R3-RL) beside the five.
study-rl: $(STAMP)
	$(HEADLESS) $(BIN)/vsrc study simulate --subjects 15 --seed 0 \
	    --methods C,H,R1,R2,R3,R3-RL --out $(OUT)/study-rl
	$(HEADLESS) $(BIN)/vsrc study analyze $(OUT)/study-rl
	@echo "The report is at $(OUT)/study-rl/report/report.html"

# Fit the synthetic population to the paper's results, then validate it on 20 unseen
# seeds (docs/calibration.md); resumable. Copy $(OUT)/calibration/population.json to
# src/vsrc/pilots/populations/paper.json to make the fit the default.
calibrate: $(STAMP)
	$(HEADLESS) $(BIN)/vsrc study calibrate --out $(OUT)/calibration --budget 150 --seeds 2

# The lockbox: the shipped population at 20 seeds chosen by a rule written down before
# their first use, opened once per population release (docs/calibration.md).
lockbox: $(STAMP)
	$(HEADLESS) $(BIN)/python experiments/lockbox.py --jobs 2

# Does the rate limiter cut the exit overshoot, and for which operators? (docs/overshoot.md)
overshoot: $(STAMP)
	$(HEADLESS) $(BIN)/python experiments/overshoot.py --out-dir $(OUT)/overshoot
	@echo "The tables are in $(OUT)/overshoot/overshoot.md"

# The baseline safety filters against the laws: safety under attack and a comparison study
# (docs/baselines.md); ~16 min on 2 cores (377 s of CPU), resumable.
baselines: $(STAMP)
	$(HEADLESS) $(BIN)/python experiments/baselines.py --out-dir $(OUT)/baselines --jobs 2
	@echo "The tables are in $(OUT)/baselines/baselines.md"

# The guarantee per vehicle: step responses, attacks, flyability and studies on every
# built-in vehicle with the paper's and the recommended options; regenerates the
# measured part of docs/vehicles.md (~10 min).
vehicles: $(STAMP)
	$(HEADLESS) $(BIN)/python experiments/vehicles.py --out-dir $(OUT)/vehicles --jobs 2
	@echo "The tables are in $(OUT)/vehicles/vehicles.md and docs/vehicles.md"

# The baseline filters' safety parameters varied one at a time: contacts under attack
# and the synthetic pilot's progress (docs/baselines.md, "Parameter sensitivity"); 2–4 min.
sensitivity: $(STAMP)
	$(HEADLESS) $(BIN)/python experiments/sensitivity.py --out-dir $(OUT)/sensitivity --jobs 2
	@echo "The tables are in $(OUT)/sensitivity/sensitivity.md"

demo: $(STAMP)
	$(HEADLESS) $(BIN)/vsrc command --stick 0.8,0.3 --position 0,-0.1 --velocity 2,0 \
	    --obstacles examples/hallway-case.csv
	$(HEADLESS) $(BIN)/vsrc field --stick 0.8,0.3 --position 0,-0.1 --velocity 2,0 \
	    --obstacles examples/hallway-case.csv --method R3 --out $(OUT)/field-hallway.png
	@echo "The picture of the risk field is at $(OUT)/field-hallway.png"

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_core.py --out $(OUT)/bench-core.md
	$(BIN)/python benchmarks/bench_sim.py --out $(OUT)/bench-sim.md
	$(BIN)/python benchmarks/bench_baselines.py --out $(OUT)/bench-baselines.md

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache .hypothesis
