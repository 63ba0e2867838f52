# Issue 6, faults in the loop: a moving textured occluder 30% of the field of view wide crosses the view every 13 s.
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/images-occluder-30.yaml -o out/x
name: images-occluder-30
description: "images mode: a moving textured occluder 30% of the field of view wide crosses the view every 13 s"
world: paper-loop
path: paper-loop
camera: fisheye-748x480
images: {fps: 10.0, speed_mps: 0.3, image_noise: 1.0, min_shared: 80}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
memory_seed: 0
sweep_seeds: 10
replay:
  controller: {kind: rt+}
  image_noise_std: 1.0
  faults: {occluder_width: 0.3}
