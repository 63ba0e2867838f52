# Faults in the loop and long runs (issue 6): `make robustness` (`make -j2 robustness` runs
# independent sweeps in parallel) sweeps every scenario of configs/scenarios/faults/ over its
# seeds, runs the 10-lap long run, and writes their tables into docs/robustness.md.
# Included by the Makefile after paper.mk (uses VISNAV, BIN, STAMP, PAPER_DEPS, PAPER_CACHE: the
# images-mode memory is the paper's).

ROBUST_OUT    := out/robustness
ROBUST_FAULTS := $(sort $(basename $(notdir $(wildcard configs/scenarios/faults/*.yaml))))
ROBUST_SWEEPS := $(foreach s,$(ROBUST_FAULTS),$(ROBUST_OUT)/sweeps/$(s)/sweep.json)

.PHONY: robustness robustness-clean

$(ROBUST_OUT)/sweeps/%/sweep.json: configs/scenarios/faults/%.yaml $(PAPER_DEPS) | $(STAMP)
	@mkdir -p $(PAPER_CACHE) $(ROBUST_OUT)/sweeps
	$(VISNAV) sweep $< -o $(@D) --cache $(PAPER_CACHE) $(SWEEP_ARGS)

# Images mode: one teach log and memory (memory_seed 0) for all; the reference builds it first.
$(filter-out $(ROBUST_OUT)/sweeps/images-none/%,$(filter $(ROBUST_OUT)/sweeps/images-%,$(ROBUST_SWEEPS))): \
  | $(ROBUST_OUT)/sweeps/images-none/sweep.json

$(ROBUST_OUT)/long-run.json: tools/long_run.py $(PAPER_DEPS) | $(STAMP)
	@mkdir -p $(@D)
	$(BIN)/python tools/long_run.py -o $@

robustness: $(ROBUST_SWEEPS) $(ROBUST_OUT)/long-run.json tools/robustness_results.py
	$(BIN)/python tools/robustness_results.py $(ROBUST_OUT) -o docs/robustness.md
	$(call elapsed,robustness,2700, for make -j2 paper robustness together)

robustness-clean:
	rm -rf $(ROBUST_OUT)
