# The paper's sensitivity study, points mode, 5 seeds per cell: `make study` runs every part with
# `visnav sweep` (tools/study.py) and writes docs/sensitivity.md. Each part is one grid: the
# product of its `set` values; `default` names the paper's setting (none for a condition such as
# the noise), which the document compares with the part's best cell.
name: sensitivity
seeds: 0-4
parts:
  - name: d-min-regular
    title: d_min against keys 1 m apart
    scenario: sim1-rtplus-noise
    set: {profile.d_min: [0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.5]}
    default: {profile.d_min: 0.8}
  - name: d-min-random
    title: d_min against keys at random spacing (0.6 to 1.4 m, 1 m on average)
    scenario: random-spacing.yaml
    set: {profile.d_min: [0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.5]}
    default: {profile.d_min: 0.8}
  - name: gains
    title: the gains k_m (13) and k_t (11)
    scenario: sim1-rtplus-noise
    set: {profile.k_m: [-0.5, -1.0, -1.5], replay.controller.k_t: [0.25, 0.5, 1.0]}
    default: {profile.k_m: -1.0, replay.controller.k_t: 0.5}
  - name: noise
    title: pixel noise on the key points and on the current views, 0 to 2 px
    scenario: sim1-rtplus
    set: {points.noise_px: [0.0, 1.0, 2.0], replay.noise_px: [0.0, 1.0, 2.0]}
  - name: controller
    title: RT against RT+ as the current views' noise grows (0.5 px on the keys)
    scenario: sim1-rtplus-noise
    set: {replay.controller.kind: [rt, rt+], replay.noise_px: [0.0, 1.0, 2.0]}
    default: {replay.controller.kind: rt+}
