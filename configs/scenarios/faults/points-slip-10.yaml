# Issue 6, faults in the loop: wheel slip: 10% always, 40% more in episodes (every 10 s, 1 s long).
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-slip-10.yaml -o out/x
name: points-slip-10
description: "points mode: wheel slip: 10% always, 40% more in episodes (every 10 s, 1 s long)"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 10
replay:
  controller: {kind: rt+}
  robot: {slip_fraction: 0.1, slip_episode_fraction: 0.4, slip_episode_rate_hz: 0.1, slip_episode_s: 1.0}
