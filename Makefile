# prunebot: `make demo` runs the main job, `make test` installs and checks everything, `make bench`
# runs the benchmarks. All three create or reuse the virtual environment in $(VENV).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.prunebot-installed
BENCH_OUT ?= benchmarks/results
BENCH_N ?= 10000

.PHONY: venv demo test lint bench clean view-screenshot

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/prunebot demo --seed 0 --robot ur5 --out out/demo --force

# The README's picture of `prunebot view`: a demo run, its first station at its first cut.
VIEW_DEMO ?= out/view-demo
view-screenshot: $(STAMP)
	$(BIN)/prunebot demo --seed 0 --robot ur5 --out $(VIEW_DEMO) --force
	$(BIN)/python -m prunebot.viewer.snapshot $(VIEW_DEMO)/stations/0/plan \
		--scene $(VIEW_DEMO)/stations/0/scene \
		--validation $(VIEW_DEMO)/stations/0/validation/report.json --out docs/images/view.png

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy prunebot
	$(BIN)/lint-imports --no-cache

test: lint
	$(BIN)/pytest -q

bench: $(STAMP)
	mkdir -p $(BENCH_OUT)
	$(BIN)/python -m benchmarks.ik --robot ur5 --n $(BENCH_N) --seed 0 --json $(BENCH_OUT)/ik_ur5.json
	$(BIN)/python -m benchmarks.ik --robot ur5 --frame tool0 --n $(BENCH_N) --seed 0 --json $(BENCH_OUT)/ik_ur5_tool0.json
	$(BIN)/python -m benchmarks.ik --robot panda --n $(BENCH_N) --seed 0 --json $(BENCH_OUT)/ik_panda.json
	$(BIN)/python -m benchmarks.ik --robot panda --frame panda_link8 --n $(BENCH_N) --seed 0 --json $(BENCH_OUT)/ik_panda_link8.json
	$(BIN)/python -m benchmarks.plant_graph --json $(BENCH_OUT)/plant_graph.json
	$(BIN)/python -m benchmarks.sim --json $(BENCH_OUT)/sim.json
	$(BIN)/python -m benchmarks.planning_core --json $(BENCH_OUT)/planning_core.json
	$(BIN)/python -m benchmarks.planning --json $(BENCH_OUT)/planning.json
	$(BIN)/python -m benchmarks.segmentation --json $(BENCH_OUT)/segmentation.json
	$(BIN)/python -m benchmarks.demo --seeds 50 --json $(BENCH_OUT)/demo.json
	$(BIN)/python -m benchmarks.fuzz --cases 832 --seed 0 --json $(BENCH_OUT)/fuzz.json

clean:
	rm -rf $(VENV) .mypy_cache .ruff_cache .pytest_cache
