# The paper's experiments (issue 4): `make paper` (`make -j2 paper` runs independent scenarios in
# parallel) runs the scenarios of configs/scenarios/, sweeps them over seeds, draws the figures
# into docs/figures/ and writes docs/results.md. Included by the Makefile (uses VISNAV, BIN, STAMP).
# Every output depends on the code and the configs, so a change reruns what it may change.

PAPER_OUT    := out/paper
# Options of every sweep (visnav sweep's executor: `make paper SWEEP_ARGS="-j 2"`, or
# SWEEP_ARGS="--executor ray --address auto" on a cluster); the results are the same bytes.
SWEEP_ARGS   ?=
PAPER_CACHE  := $(PAPER_OUT)/cache
PAPER_POINTS := sim1-rt sim1-rtplus sim1-rtplus-noise sim1-rt-noise sim1-rt-none sim1-centroid sim1-pose \
                sim2-rt sim2-rtplus sim2-centroid sim2-pose
PAPER_IMAGES := sim1-images-rtplus sim1-images-rt real-living-room
# The scenarios of the 100%-completion target (each over its sweep_seeds: 20).
PAPER_SWEEPS := sim1-rt sim1-rtplus sim1-rtplus-noise sim1-rt-noise sim2-rt sim2-rtplus sim1-images-rtplus
# Held out (issue 11): paths and worlds no default was chosen on, reported in their own section.
PAPER_HELDOUT := $(sort $(basename $(notdir $(wildcard configs/scenarios/heldout/*.yaml))))
PAPER_DEPS   := $(filter-out configs/scenarios/%,$(wildcard visnav_cli/*.py visnav_cli/*/*.py configs/*/*.yaml))

PAPER_RUNS    := $(foreach s,$(PAPER_POINTS) $(PAPER_IMAGES),$(PAPER_OUT)/$(s)/run.json)
PAPER_SWEEPED := $(foreach s,$(PAPER_SWEEPS),$(PAPER_OUT)/sweeps/$(s)/sweep.json) \
                 $(foreach s,$(PAPER_HELDOUT),$(PAPER_OUT)/heldout/$(s)/sweep.json)

.PHONY: paper paper-clean

$(PAPER_OUT)/%/run.json: configs/scenarios/%.yaml $(PAPER_DEPS) | $(STAMP)
	@mkdir -p $(PAPER_CACHE)
	$(VISNAV) scenario run $< -o $(@D) --cache $(PAPER_CACHE)

$(PAPER_OUT)/sweeps/%/sweep.json: configs/scenarios/%.yaml $(PAPER_DEPS) | $(STAMP)
	@mkdir -p $(PAPER_CACHE) $(PAPER_OUT)/sweeps
	$(VISNAV) sweep $< -o $(@D) --cache $(PAPER_CACHE) $(SWEEP_ARGS) $(KEEP_RUNS)

# tools/paper_results.py measures "v follows the curvature" on the driven speed of every run of
# the noisy sweep (DIR/runs/seed-N.mcap) and of its scenario run: keep that sweep's run files.
$(PAPER_OUT)/sweeps/sim1-rtplus-noise/sweep.json: KEEP_RUNS := --keep-runs

$(PAPER_OUT)/heldout/%/sweep.json: configs/scenarios/heldout/%.yaml $(PAPER_DEPS) | $(STAMP)
	@mkdir -p $(PAPER_CACHE) $(PAPER_OUT)/heldout
	$(VISNAV) sweep $< -o $(@D) --cache $(PAPER_CACHE) $(SWEEP_ARGS)

# Images mode: one teach log and memory (memory_seed 0) for all; build it once, then reuse it.
$(PAPER_OUT)/sim1-images-rt/run.json $(PAPER_OUT)/sweeps/sim1-images-rtplus/sweep.json: \
  | $(PAPER_OUT)/sim1-images-rtplus/run.json

# docs/figures/GROUP/*.png: visnav report over the runs of the group (tools/paper_results.py
# FIGURE_GROUPS titles the same groups).
define paper_figures
docs/figures/$(1)/top_view.png: $(foreach r,$(2),$(PAPER_OUT)/$(r)/run.json)
	@mkdir -p $$(@D)
	$$(VISNAV) report $(foreach r,$(2),$(PAPER_OUT)/$(r)/run.mcap) -o $$(@D)
PAPER_FIGURES += docs/figures/$(1)/top_view.png
endef
$(eval $(call paper_figures,sim1,sim1-rt sim1-rtplus sim1-centroid sim1-pose))
$(eval $(call paper_figures,sim1-noise,sim1-rtplus sim1-rtplus-noise))
$(eval $(call paper_figures,sim2,sim2-rt sim2-rtplus sim2-centroid sim2-pose))
$(eval $(call paper_figures,images,sim1-images-rtplus sim1-images-rt))
$(eval $(call paper_figures,real,real-living-room))

paper: $(PAPER_RUNS) $(PAPER_SWEEPED) $(PAPER_FIGURES) tools/paper_results.py
	$(BIN)/python tools/paper_results.py $(PAPER_OUT) --figures docs/figures -o docs/results.md
	$(call elapsed,paper,2700, for make -j2 paper robustness together)

paper-clean:
	rm -rf $(PAPER_OUT) docs/figures docs/results.md
