# Simulation 1 in images mode, RT+ (11): the rendered paper-loop world through the real fisheye.
# The paper's section IV-A, method.md section 8. Run it with
#   visnav scenario run configs/scenarios/sim1-images-rtplus.yaml -o out/paper/sim1-images-rtplus
# The memory comes from a teach log (visnav simulate teach) and visnav build-memory (keys about
# 1 m apart by the shared-feature rule); every seed of a sweep replays the one memory of
# memory_seed 0, and a sweep runs 20 seeds (an images-mode run takes about a minute).
name: sim1-images-rtplus
description: "Simulation 1 in images mode: rendered paper-loop world, fisheye-748x480 camera, memory from a teach log at 0.3 m/s and 10 fps (build-memory, N_min 80: keys about 1 m apart), d_min 0.8 m, v 0.2-0.4 m/s, RT+ (11) on the path"
world: paper-loop
path: paper-loop
camera: fisheye-748x480
images: {fps: 10.0, speed_mps: 0.3, image_noise: 1.0, min_shared: 80}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
replay:
  controller: {kind: rt+}
  image_noise_std: 1.0
memory_seed: 0
sweep_seeds: 20
