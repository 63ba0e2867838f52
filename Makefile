# visnav: every target bootstraps .venv itself, so a fresh clone needs only Python 3.11.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
VISNAV := $(BIN)/visnav
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: help setup test lint demo evaluate bench performance study autonomy clean
.DEFAULT_GOAL := help

help:
	@echo "make demo   run the main job end to end on the bundled default data"
	@echo "make test   run the test suite"
	@echo "make lint   ruff (lint and format check) and mypy (strict on the core)"
	@echo "make evaluate  open-loop evaluation of repeat runs beside the corridor (visnav evaluate), in out/evaluate/"
	@echo "make bench  print the benchmark figures"
	@echo "make performance  the same, with a profile of the images-mode step, into docs/performance.md"
	@echo "make paper the paper's experiments as a batch (make -j2 paper), writes docs/results.md"
	@echo "make robustness  faults in the loop and the long run (make -j2 robustness), writes docs/robustness.md"
	@echo "make study  the sensitivity study (configs/studies/sensitivity.yaml), writes docs/sensitivity.md"
	@echo "make autonomy  the long-haul autonomy study (configs/studies/autonomy.yaml), writes docs/autonomy.md"
	@echo "make setup  create .venv and install visnav with its test extras"

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,lint]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

datasets/paper-loop-teach.mcap: $(STAMP)
	$(VISNAV) simulate teach --world paper-loop --path paper-loop --camera fisheye-748x480 -o $@

out/demo/paper-loop-memory.mcap: datasets/paper-loop-teach.mcap
	mkdir -p out/demo
	$(VISNAV) build-memory $< -o $@

out/demo/run.mcap: out/demo/paper-loop-memory.mcap
	$(VISNAV) profile $< -o out/demo/paper-loop-profile.csv --plot out/demo/paper-loop-profile.png
	$(VISNAV) replay $< --controller rt+ -o $@

# The whole pipeline on the paper-loop: teach log (fisheye images), visual memory (key table),
# velocity profile (CSV + plot), closed-loop replay (RT+) and its figures, all in out/demo/.
demo: out/demo/run.mcap
	$(VISNAV) inspect datasets/paper-loop-teach.mcap
	$(VISNAV) report out/demo/run.mcap -o out/demo
	@echo "demo outputs: out/demo/ (memory, profile, run.mcap + run.json, figures *.png)"

# Open-loop evaluation (visnav evaluate) of recorded repeat runs: the corridor taught once through the
# fisheye, repeated 0.25 m to the right and to the left of its path, each run evaluated against the
# memory with RT+; the evaluations (eval-*.mcap + .json) and their figures in out/evaluate/.
EVALUATE := out/evaluate
EVALUATE_SCENE := --world corridor --path corridor-s --camera fisheye-748x480
evaluate: $(STAMP)
	mkdir -p $(EVALUATE)
	$(VISNAV) simulate teach $(EVALUATE_SCENE) -o $(EVALUATE)/teach.mcap
	$(VISNAV) build-memory $(EVALUATE)/teach.mcap -o $(EVALUATE)/memory.mcap
	$(VISNAV) simulate teach $(EVALUATE_SCENE) --offset -0.25,0 --seed 1 -o $(EVALUATE)/repeat-right.mcap
	$(VISNAV) simulate teach $(EVALUATE_SCENE) --offset 0.25,0 --seed 2 -o $(EVALUATE)/repeat-left.mcap
	$(VISNAV) evaluate $(EVALUATE)/memory.mcap $(EVALUATE)/repeat-right.mcap --controller rt+ -o $(EVALUATE)/eval-right.mcap
	$(VISNAV) evaluate $(EVALUATE)/memory.mcap $(EVALUATE)/repeat-left.mcap --controller rt+ -o $(EVALUATE)/eval-left.mcap
	$(VISNAV) report $(EVALUATE)/eval-right.mcap $(EVALUATE)/eval-left.mcap -o $(EVALUATE)

bench: $(STAMP)
	@set -e; for f in bench/bench_*.py; do OPENBLAS_NUM_THREADS=1 $(BIN)/python $$f; done

performance: $(STAMP) datasets/paper-loop-teach.mcap
	$(BIN)/python tools/performance_doc.py -o docs/performance.md

include paper.mk
include robustness.mk

clean:
	rm -rf datasets/*.mcap out build

# The sensitivity study: one visnav sweep per part, resumable (out/study/PART/cache); STUDY_ARGS
# may add "--executor ray [--address ADDR]".
STUDY_JOBS ?= 2
STUDY_ARGS ?=
study: $(STAMP)
	$(BIN)/python tools/study.py configs/studies/sensitivity.yaml -o out/study -j $(STUDY_JOBS) $(STUDY_ARGS) --doc docs/sensitivity.md

# The long-haul autonomy study: runs drawing their path, start and faults from their seed until each
# part has driven its km; resumable (out/autonomy/PART/cache). AUTONOMY_ARGS may add
# "--executor ray [--address ADDR]", or "--km 0.2" for a short try.
AUTONOMY_JOBS ?= 2
AUTONOMY_ARGS ?=
autonomy: $(STAMP)
	$(BIN)/python tools/autonomy.py configs/studies/autonomy.yaml -o out/autonomy -j $(AUTONOMY_JOBS) $(AUTONOMY_ARGS) --doc docs/autonomy.md
