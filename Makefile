# cpo: thin wrappers around the `cpo` command (see README.md)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.setup-stamp
CPO    := $(BIN)/cpo

INSTANCE ?=
PROFILE  ?=
SOLVER   ?= highs
N        ?=
MODEL    ?=
TIME_LIMIT ?= 600
GAP      ?=
ARGS     ?=

.PHONY: setup test lint instance solve export readme-methods bench bench-instances bench-exact bench-orlib bench-models \
	bench-rwls bench-mr bench-repro bench-cad bench-behaviour bench-budgets bench-scale bench-scenes bench-supervoxels bench-continuous bench-designer bench-dask bench-tables bench-smoke bench-peers probe-inputs tables design help

help:
	@echo "make setup                       create .venv with the pinned packages"
	@echo "make test                        lint and run the tests (sets up first when needed)"
	@echo "make solve [INSTANCE=NAME]       build if needed and solve (SOLVER, N, MODEL, TIME_LIMIT, GAP, ARGS)"
	@echo "make export INSTANCE=NAME OUT=F  write the model as MPS/LP (MODEL, N)"
	@echo "make instance INSTANCE=NAME      build an instance (PROFILE=thesis|physical, ARGS=...)"
	@echo "make design [INSTANCE=NAME]      the camera designer in the browser (RESULT=R.json opens a result)"
	@echo "make bench                       all benchmark scripts (long; not tests)"
	@echo "make bench-instances             time the thesis-profile generator on the 12 thesis grids"
	@echo "make bench-supervoxels           Pub3 supervoxels vs VCCS (PCL) vs SLIC-3D on 120 labelled RGB-D scans"
	@echo "make bench-peers                 cpo against plain HiGHS, SCIP, CBC and CP-SAT on cpo's exported models"
	@echo "make probe-inputs                the hardening issue's 78 bad inputs, one cpo command each: what happens now"

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@sh .ci/system-deps.sh
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24"
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[dev]"
	@sh .ci/build-vccs.sh $(BIN)
	@touch $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python tests/architecture.py --quiet

PYTEST_ARGS ?=
test: $(STAMP) lint
	$(BIN)/python -m pytest -q -n auto --dist worksteal $(PYTEST_ARGS)

instance: $(STAMP)
	$(CPO) instance $(or $(INSTANCE),dozer) $(if $(PROFILE),--profile $(PROFILE)) $(ARGS)

solve: $(STAMP)
	$(CPO) solve $(INSTANCE) $(if $(PROFILE),--profile $(PROFILE)) --method $(SOLVER) $(if $(N),-p n=$(N)) $(if $(MODEL),--model $(MODEL)) \
		--time-limit $(TIME_LIMIT) $(if $(GAP),--gap $(GAP)) $(ARGS)

design: $(STAMP)
	$(CPO) design $(or $(INSTANCE),dozer) $(if $(PROFILE),--profile $(PROFILE)) $(if $(RESULT),--result $(RESULT)) $(ARGS)

OUT ?= model.mps
export: $(STAMP)
	$(CPO) export $(INSTANCE) $(if $(PROFILE),--profile $(PROFILE)) $(if $(MODEL),--model $(MODEL)) $(if $(N),-p n=$(N)) --out $(OUT) $(ARGS)

bench: bench-repro bench-budgets bench-cad bench-instances bench-exact bench-scale bench-scenes bench-supervoxels bench-continuous bench-dask bench-orlib bench-models bench-rwls bench-tables

tables: $(STAMP)
	$(CPO) tables $(ARGS)

bench-tables: $(STAMP)
	$(CPO) bench analysis/grids/pub2-simulated.toml
	$(CPO) bench analysis/grids/pub2-real.toml
	$(CPO) bench analysis/grids/pub1.toml
	$(CPO) bench analysis/grids/pub1-proven.toml
	$(CPO) tables

bench-smoke: $(STAMP)
	$(CPO) bench analysis/grids/smoke.toml --out results/smoke/smoke.jsonl
	$(CPO) tables results/smoke/smoke.jsonl --out results/smoke/tables

bench-rwls: $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt "ortools==9.15.6755"
	$(BIN)/python analysis/bench/bench_rwls.py $(ARGS)

readme-methods: $(STAMP)
	$(BIN)/python -c "import re, pathlib; from cpo.solvers.registry import markdown_table as t; \
	p = pathlib.Path('README.md'); s = p.read_text(); \
	p.write_text(re.sub(r'(<!-- methods -->\n).*?(<!-- /methods -->)', lambda m: m.group(1) + t() + '\n' + m.group(2), s, flags=re.S))"

bench-scale: $(STAMP)
	$(BIN)/python analysis/bench/bench_scale.py $(ARGS)

bench-scenes: $(STAMP)
	$(BIN)/python analysis/bench/bench_scenes.py $(ARGS)

bench-peers: $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt "ortools==9.15.6755"
	$(BIN)/python analysis/bench/bench_peers.py $(ARGS)

probe-inputs: $(STAMP)
	$(BIN)/python analysis/bench/probe_inputs.py $(ARGS)

bench-supervoxels: $(STAMP)
	@sh .ci/build-vccs.sh $(BIN)
	$(BIN)/python analysis/bench/bench_supervoxels.py $(ARGS)

bench-cad: $(STAMP)
	$(BIN)/python analysis/bench/bench_cad.py $(ARGS)

bench-continuous: $(STAMP)
	$(BIN)/python analysis/bench/bench_continuous.py $(ARGS)

bench-dask: $(STAMP)
	$(BIN)/python analysis/bench/bench_dask.py $(ARGS)

BEHAVIOUR_OUT ?= results/behaviour
bench-behaviour: $(STAMP)
	$(CPO) bench analysis/grids/smoke.toml --out $(BEHAVIOUR_OUT)/smoke.jsonl
	$(CPO) bench analysis/grids/behaviour-exact32.toml --out $(BEHAVIOUR_OUT)/exact32.jsonl
	$(CPO) bench analysis/grids/behaviour-greedy.toml --out $(BEHAVIOUR_OUT)/greedy.jsonl
	$(CPO) solve bulldozer-128 --no-picture --no-scene --json $(BEHAVIOUR_OUT)/headline.json
	$(if $(BEFORE),$(BIN)/python analysis/bench/compare_runs.py $(foreach f,smoke.jsonl exact32.jsonl greedy.jsonl headline.json,$(BEFORE)/$(f) $(BEHAVIOUR_OUT)/$(f)))

bench-repro: $(STAMP)
	$(BIN)/python analysis/bench/bench_repro.py $(ARGS)

bench-budgets: $(STAMP)
	$(BIN)/python analysis/bench/bench_budgets.py $(ARGS)

bench-designer: $(STAMP)
	$(BIN)/python analysis/bench/bench_designer.py $(ARGS)

bench-mr: $(STAMP)
	$(BIN)/python analysis/bench/bench_mr.py $(ARGS)

bench-instances: $(STAMP)
	$(BIN)/python analysis/bench/bench_instances.py $(ARGS)

bench-exact: $(STAMP)
	$(BIN)/python analysis/bench/bench_exact.py $(ARGS)

bench-orlib: $(STAMP)
	$(BIN)/python analysis/bench/bench_orlib.py $(ARGS)

bench-models: $(STAMP)
	$(BIN)/python analysis/bench/bench_models.py $(ARGS)
