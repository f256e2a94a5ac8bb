# pathbench — every install step lives here. `make test` and `make run` work on a fresh machine.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PB     := $(VENV)/bin/pathbench
STAMP  := $(VENV)/.installed

.PHONY: install lock docs run study-full matched readme readme-check check demo smoke test lint bench clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

## constraints.txt from a fresh resolve of pyproject.toml's newest allowed versions (then
## make run, make test and make readme on them before committing the new file)
lock:
	rm -rf /tmp/pathbench-lock && $(PYTHON) -m venv /tmp/pathbench-lock
	/tmp/pathbench-lock/bin/pip install --quiet --upgrade pip
	/tmp/pathbench-lock/bin/pip install --quiet '.[test]'
	$(PYTHON) tools/write_constraints.py /tmp/pathbench-lock/bin/python constraints.txt

## the main job: the paper's campaigns (lateral, longitudinal, robustness), the fair
## comparison study in brief (compare_quick: every axis of a verdict on fewer cells), their
## reports, and the example plugin's score card on the quick suite (the suite's built-ins
## computed once into the user's pathbench cache, then reused); all resumable. The full studies, whose verdicts the README's headline gives,
## are make study-full.
## --force: after the campaigns or pathbench change, the folders are brought up to date
## (results whose job ids still match and that this code made are kept, the rest run)
run: install
	@mkdir -p results && date +%s > results/.run_started
	$(PB) run campaigns/paper.yaml --out results/paper --force
	$(PB) report results/paper
	$(PB) run campaigns/longitudinal.yaml --out results/longitudinal --force
	$(PB) report results/longitudinal
	$(PB) identify --input square,sine --claims campaigns/claims/paper.yaml --out results/identify
	$(PB) report results/identify
	$(PB) run campaigns/robustness.yaml --out results/robustness --force
	$(PB) report results/robustness
	$(PB) run campaigns/long_drive.yaml --out results/long_drive --force
	$(PB) report results/long_drive
	for t in pure_pursuit stanley pid lqr mpc; do \
	  $(PB) analyze $$t --speed-kmh 10:50:9 --sweep extra_steer_delay=0:0.2:11 --check \
	    --out results/analyze/$$t || exit 1; done
	$(PB) study campaigns/compare_quick.yaml --out results/compare_quick
	$(PB) report results/compare_quick
	rm -rf results/evaluate/quick  # the card's time is then a later call's: the plugin alone
	$(PB) evaluate examples/starter/pure_pursuit_ff.py --suite quick --out results/evaluate/quick
	@$(PY) tools/run_time.py results/.run_started results/run.json compare_quick

## the full comparison studies (the README's headline): every tracker tuned three times on
## the e2o and on CommonRoad's vehicle 2, held-out nominal, perturbed, with every replicate's
## gains, on the EKF (5 seeds, with and without GNSS) and on CommonRoad's multi-body model;
## then the example plugin's score card on the standard suite
study-full: install
	@mkdir -p results && date +%s > results/.study_started
	$(PB) study campaigns/compare.yaml --out results/compare
	$(PB) report results/compare
	$(PB) study campaigns/compare_bmw320i.yaml --out results/compare_bmw320i
	$(PB) report results/compare_bmw320i
	rm -rf results/evaluate/standard
	$(PB) evaluate examples/starter/pure_pursuit_ff.py --suite standard --out results/evaluate/standard
	@$(PY) tools/run_time.py results/.study_started results/study_full.json compare compare_bmw320i

## the matched baselines of the longitudinal campaign (PIDs tuned to the adaptive
## controllers' nominal responses), written into campaigns/fragments/longitudinal_matched.yaml
matched: install
	$(PB) match campaigns/longitudinal.yaml --reference adaptive_pid --label pid_matched --write campaigns/fragments/longitudinal_matched.yaml
	$(PB) match campaigns/longitudinal.yaml --reference adaptive_pid_paper --label pid_matched_paper --write campaigns/fragments/longitudinal_matched.yaml

## README's "What the benchmark finds", cut from the reports of make run and make study-full
readme: install
	$(PY) tools/update_readme.py

## the docs site: the generated references (CLI, campaign YAML), then mkdocs build --strict
## into site/ (open site/index.html)
docs: install
	$(PY) tools/make_docs.py
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

## the developers' check before a commit: the README's generated blocks equal this machine's
## make run and make bench results (not part of make test: a user's machine gives other times)
readme-check: install
	$(PY) tools/update_readme.py --check

## everything the developers run before committing: lint, then the README check
check: lint readme-check

## every tracker on every course with default gains, one figure
demo: install
	$(PB) demo --out results/demo

## the CI smoke campaign, from scratch, and a check of its result files
smoke: install
	rm -rf results/smoke
	$(PB) run campaigns/smoke.yaml --out results/smoke --quiet
	$(PY) benchmarks/check_results.py results/smoke

## the test suite (what CI runs); installs Debian's chromium for the report test when root
test: install
	-@command -v chromium >/dev/null 2>&1 || [ "$$(id -u)" != 0 ] || \
	  { echo "installing Debian's chromium for the report's browser test (about a minute)"; \
	    (apt-get update -qq && apt-get install -y -qq chromium) >/dev/null 2>&1; } || \
	  echo "chromium could not be installed: the browser test will be skipped"
	@mkdir -p results && date +%s > results/.test_started
	$(PY) -m pytest -q -n auto
	@$(PY) tools/run_time.py --suite results/.test_started results/test.json

lint: install
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

## speed benchmark (not part of the tests); its figures go to results/, and `make readme`
## puts them in the README's speed table
bench: install
	mkdir -p results
	$(PY) benchmarks/bench.py --json results/bench.json
	$(PY) benchmarks/memory.py --json results/memory.json
	$(PY) benchmarks/scale.py --jobs 1000 --json results/bench.json
	$(PY) benchmarks/scale.py --jobs 1000 --traces none --json results/bench.json
	$(PY) benchmarks/scale.py --jobs 1000 --executor dask --json results/bench.json
	$(PY) benchmarks/scale.py --jobs 10000 --traces none --json results/bench.json
	$(PY) benchmarks/scale.py --jobs 100000 --traces none --json results/bench.json

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
