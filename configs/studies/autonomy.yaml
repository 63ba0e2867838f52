# The long-haul autonomy study: `make autonomy` (tools/autonomy.py) writes docs/autonomy.md.
# Each part repeats its base scenario (with `settings`: memory_seed fixed, so that the runs on a
# path repeat one memory, as a robot repeats what it was taught once) until the robot has driven
# at least `km`; run S draws from its seed (visnav_cli/evaluation/autonomy.py) its path (a bundled
# one, or with generated_share one of generated_pool generated ones), its start offset (within
# +-start_left_m and +-start_heading_deg; with start_mid_probability part-way along the path,
# relocalising) and its faults: each with its probability, at a level u uniform in [0, 1] that
# sets every key of the fault to at_zero + u (at_full - at_zero). The full levels are the
# strongest of the robustness study (configs/scenarios/faults/).
name: autonomy
description: "visual teach and repeat over many km: random paths, starts and faults"
parts:
  - name: points
    scenario: sim1-rtplus-noise
    settings: {memory_seed: 0}
    km: 30
    paths:
      - {path: paper-loop, world: paper-loop}
      - {path: corridor-s}
      - {path: room-loop}
      - {path: mixed-tight}
    generated_share: 0.5
    generated_pool: 40
    generated_length_m: [30.0, 80.0]
    start_left_m: 1.0
    start_heading_deg: 20.0
    start_mid_probability: 0.1
    start_mid_fraction: 0.5
    faults:
      - {name: dropped frames, probability: 0.2, keys: {replay.faults.drop_rate: [0.0, 0.7]}}
      - {name: starved frames, probability: 0.2, keys: {replay.faults.starve_rate: [0.0, 0.6]}}
      - {name: occluder, probability: 0.2, keys: {replay.faults.occluder_width: [0.0, 0.6]}}
      - {name: outliers, probability: 0.2, keys: {replay.faults.outlier_fraction: [0.0, 0.6]}}
      - name: wheel slip
        probability: 0.2
        keys:
          replay.robot.slip_fraction: [0.0, 0.1]
          replay.robot.slip_episode_fraction: [0.0, 0.4]
          replay.robot.slip_episode_rate_hz: [0.1, 0.1]
          replay.robot.slip_episode_s: [1.0, 1.0]
  - name: images
    scenario: sim1-images-rtplus
    km: 5
    paths:
      - {path: paper-loop, world: paper-loop}
      - {path: corridor-s, world: corridor}
      - {path: room-loop, world: room}
      - {path: mixed-tight}
    generated_share: 0.5
    generated_pool: 4
    generated_length_m: [30.0, 60.0]
    start_left_m: 1.0
    start_heading_deg: 20.0
    start_mid_probability: 0.1
    start_mid_fraction: 0.5
    faults:
      - {name: dropped frames, probability: 0.15, keys: {replay.faults.drop_rate: [0.0, 0.3]}}
      - {name: starved frames, probability: 0.15, keys: {replay.faults.starve_rate: [0.0, 0.2]}}
      - {name: occluder, probability: 0.15, keys: {replay.faults.occluder_width: [0.0, 0.3]}}
      - {name: outliers, probability: 0.15, keys: {replay.faults.outlier_fraction: [0.0, 0.3]}}
      - {name: motion blur, probability: 0.15, keys: {replay.faults.blur_px: [0.0, 11.0]}}
      - name: lighting (dark to bright)
        probability: 0.15
        keys: {replay.faults.gain: [0.5, 1.6], replay.faults.gamma: [1.5, 0.7]}
      - {name: bright patch, probability: 0.15, keys: {replay.faults.patch_level: [0.0, 150.0]}}
      - name: wheel slip
        probability: 0.15
        keys:
          replay.robot.slip_fraction: [0.0, 0.1]
          replay.robot.slip_episode_fraction: [0.0, 0.4]
          replay.robot.slip_episode_rate_hz: [0.1, 0.1]
          replay.robot.slip_episode_s: [1.0, 1.0]
