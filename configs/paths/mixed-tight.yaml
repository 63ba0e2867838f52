# A held-out path (issue 11): tighter, mixed curves than any other bundled path (radii 1.0-2.5 m,
# turns of 60-150 deg, S-bends without a straight between them). No controller default was chosen on
# it; configs/scenarios/heldout/ replays it.
name: mixed-tight
start: [0.0, 0.0, 0.0]
smoothing_m: 0.25
segments:
  - {kind: straight, length_m: 2.0}
  - {kind: arc, radius_m: 1.5, angle_deg: 120}
  - {kind: arc, radius_m: 2.0, angle_deg: -150}
  - {kind: straight, length_m: 1.5}
  - {kind: arc, radius_m: 1.0, angle_deg: 90}
  - {kind: arc, radius_m: 2.5, angle_deg: -60}
  - {kind: straight, length_m: 2.0}
