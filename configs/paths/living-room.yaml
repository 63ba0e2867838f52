# A path like the paper's real one (section IV-B, Fig. 8(a)): about 7 m across the 6 x 8 m
# living-room world, a gentle S (two 45 deg bends of radius 2 m); x, z in metres, phi in degrees,
# arcs turn left for positive angle_deg.
name: living-room
start: [1.1, -3.2, 0.0]
smoothing_m: 0.25
segments:
  - {kind: straight, length_m: 1.5}
  - {kind: arc, radius_m: 2.0, angle_deg: 45}
  - {kind: straight, length_m: 1.5}
  - {kind: arc, radius_m: 2.0, angle_deg: -45}
  - {kind: straight, length_m: 1.0}
