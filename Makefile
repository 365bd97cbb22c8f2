# isu-pipeline: the robust-design study of Sun, Chang, Kim, Appl. Sci. 2025, 15, 6789.
# `make all` runs the study on CONFIG (default configs/paper.yaml); `make test` runs the tests.
# Each stage target has real file prerequisites: it reruns when its inputs, the
# config file or the code changed, and the stage itself skips work whose
# outputs still match the config and the code.

CONFIG ?= configs/paper.yaml
RUN := $(basename $(notdir $(CONFIG)))
DATA := data/$(RUN)
VENV := .venv
PYTHON ?= python3
PY := $(VENV)/bin/python
ISU := $(VENV)/bin/isu
STAMP := $(VENV)/.installed
PKG := $(shell find pipeline -name '*.py' 2>/dev/null)
STAGE = $(ISU) $(1) --config $(CONFIG) --skip-current

.DEFAULT_GOAL := help
.PHONY: help install all sample simulate fit sensitivity optimize refine verify trajectories audit report replicates test test-slow benchmark clean browser

## help: list the targets
help:
	@echo "isu-pipeline (CONFIG=$(CONFIG), run folder $(DATA))"
	@grep -E '^## ' $(MAKEFILE_LIST) | sed -e 's/^## /  make /'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[cluster,test]'
	$(ISU) evaluate --design L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3 --temperature 20 --frequency 3 > /dev/null  # compiles the ride kernel into its disk cache
	$(PY) -c 'from pipeline.model import BASELINE_DESIGN, sun2025; from pipeline.model.ride.steady import steady_trajectory; steady_trajectory(BASELINE_DESIGN, 20.0, 3.0, 0.05, sun2025())'  # and the trajectory recorder
	$(ISU) evaluate --design L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3 --road D --speed 10 --seeds 1 > /dev/null  # and the terrain kernel (about 40 s to compile)
	touch $@

## install: build .venv from pyproject.toml (every other target does this first)
install: $(STAMP)

# One rule per stage of pipeline/graph.py (tests/unit/test_graph.py checks them against it): a stage's
# file is its first output (metamodels/selection.json and report/report.html stand for those folders),
# its prerequisites are the files of the stages whose outputs it reads; a stage that reads no artifact
# depends on the config file and the package sources. `--skip-current` makes each stage do nothing when
# its outputs still match the config and the code; `touch` then dates the file for make.

$(DATA)/samples.parquet: $(CONFIG) $(PKG) | $(STAMP)
	$(call STAGE,sample) && touch $@

$(DATA)/simulations.parquet: $(DATA)/samples.parquet
	$(call STAGE,simulate) && touch $@

$(DATA)/validation.csv: $(DATA)/simulations.parquet
	$(call STAGE,fit) && touch $@

$(DATA)/pareto_initial.csv: $(DATA)/validation.csv
	$(call STAGE,optimize) && touch $@

$(DATA)/infill.parquet: $(DATA)/simulations.parquet $(DATA)/validation.csv $(DATA)/pareto_initial.csv
	$(call STAGE,refine) && touch $@

$(DATA)/sobol.csv: $(DATA)/infill.parquet
	$(call STAGE,sensitivity) && touch $@

$(DATA)/verification.csv: $(DATA)/infill.parquet
	$(call STAGE,verify) && touch $@

$(DATA)/trajectories.parquet: $(DATA)/infill.parquet
	$(call STAGE,trajectories) && touch $@

$(DATA)/audit_front.csv: $(CONFIG) $(PKG) | $(STAMP)
	$(call STAGE,audit) && touch $@

# The report's optional inputs (pipeline/graph.py): the audit, when one has been run.
AUDITED := $(wildcard $(DATA)/audit_front.csv)

$(DATA)/report/report.html: $(DATA)/samples.parquet $(DATA)/simulations.parquet $(DATA)/validation.csv \
		$(DATA)/sobol.csv $(DATA)/infill.parquet $(DATA)/verification.csv $(DATA)/trajectories.parquet $(AUDITED)
	$(call STAGE,report) && touch $@

## sample: Latin-hypercube sample of the design space -> data/<run>/samples.parquet
sample: $(DATA)/samples.parquet
## simulate: full model over every sample x condition (parallel, resumable) -> simulations/responses.parquet
simulate: $(DATA)/simulations.parquet
## fit: Kriging / RBF / response-surface metamodels, validated -> validation.csv, metamodels_initial/
fit: $(DATA)/validation.csv
## optimize: NSGA-II on the metamodels + local polish -> pareto_initial.csv, optimum_initial.json
optimize: $(DATA)/pareto_initial.csv
## refine: infill rounds on the front (full model, resumable), refit, reoptimize -> infill.parquet, refine_history.csv, metamodels/, pareto.csv, optimum.json
refine: $(DATA)/infill.parquet
## sensitivity: Sobol indices on the final (refined) metamodels with bootstrap intervals -> sobol.csv
sensitivity: $(DATA)/sobol.csv
## verify: the full model at the optimum and the front -> verification.csv
verify: $(DATA)/verification.csv
## trajectories: the baseline's static curves and steady trajectories for Figs. 7-12, the optimum's basins -> trajectories.parquet, basins.parquet
trajectories: $(DATA)/trajectories.parquet
## audit: NSGA-II on the full model (audit section; not part of all) -> audit_front.csv, audit.json; then make report
audit: $(DATA)/audit_front.csv
	@echo "audit done: $(DATA)/audit.json (\`make report\` compares it with the surrogate pipeline)"
## report: figures and report.md / report.html from the run's artifacts (and the audit, if run) -> report/
report: $(DATA)/report/report.html
# One process (`isu run`): every stage of the graph whose outputs do not match the config and the code, in
# order, the independent ones after refine side by side (run.jobs); the stage targets above do the same one
# stage at a time.
## all: the whole study on CONFIG (default configs/paper.yaml; CONFIG=configs/paper-a020.yaml for 0.2 m)
all: | $(STAMP)
	$(ISU) run --config $(CONFIG)
	@echo "study done: $(DATA)/report/report.html"

## replicates: the study on each of replicates.seeds (run folders <run>-seed<k>; not part of all) -> replicates.csv, replicates.md
replicates: | $(STAMP)
	$(ISU) replicates --config $(CONFIG)
	@echo "replicates done: $(DATA)/replicates.md"

## browser: install headless Chromium for the report's HTML test (Debian; skipped where apt is missing)
browser:
	@command -v chromium >/dev/null 2>&1 || ( command -v apt-get >/dev/null 2>&1 && \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	  || echo "chromium could not be installed: the HTML render test will be skipped" )

## test: the test suite (unit + integration, under ~10 minutes)
test: $(STAMP) browser
	$(PY) -m pytest -q

## test-slow: the long checks too (marker `slow`)
test-slow: $(STAMP) browser
	$(PY) -m pytest -q -m "slow or not slow"

## benchmark: speed of the compiled batch model (sinusoid and terrain studies) against a plain solve_ivp loop
benchmark: $(STAMP)
	$(PY) benchmarks/simulate.py
	$(PY) benchmarks/terrain.py

## clean: remove the run folder of CONFIG
clean:
	rm -rf $(DATA)
