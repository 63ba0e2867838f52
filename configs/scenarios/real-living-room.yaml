# The paper's real experiment (section IV-B, Fig. 8), in the simulator: a living room, the paper's
# 185 deg fisheye at 640x480 looking forward, a constant v = 0.1 m/s, d_min = 0.6 m, and RT (10)
# from a start off the learned path. Run it with
#   visnav scenario run configs/scenarios/real-living-room.yaml -o out/paper/real-living-room
# The memory comes from a teach log (visnav simulate teach at 0.1 m/s, 10 fps) and visnav
# build-memory (the shared-feature rule) with N_min 120, which puts the keys 0.66 to 0.80 m
# apart: at least d_min, as the paper assumes. With N_min 80 they were about 0.9 m apart, the
# timing d_min / v = 6 s switched ahead of the robot, and the sweep of 3 seeds lost 2 at key 6
# of 8 (N_min 120: 3 of 3 completed). Measured at commit f22d0d1 (before the profile's 1 s
# timing floor) with
#   visnav sweep configs/scenarios/real-living-room.yaml -o out/paper/real-living-room-sweep
# (min_shared 80, then 120); the spacing is that of the consecutive key poses of the memory that
#   visnav scenario run configs/scenarios/real-living-room.yaml -o out/rl2
# caches in out/rl2/cache (that commit names no command for the spacing itself).
name: real-living-room
description: "The paper's real experiment (Fig. 8) in the simulator: living-room world (6 x 8 m), a 7 m S path, fisheye185-640x480 camera (equidistant, 185 deg across), memory from a teach log at 0.1 m/s and 10 fps (build-memory, N_min 120: keys 0.66-0.80 m apart), constant v 0.1 m/s, d_min 0.6 m, RT (10) starting 0.4 m to the right of the path (x = 1.5 m; the path starts at (1.1, -3.2) heading +z), parallel to it"
world: living-room
path: living-room
camera: fisheye185-640x480
images: {fps: 10.0, speed_mps: 0.1, image_noise: 1.0, min_shared: 120}
profile: {v_min: 0.1, v_max: 0.1, d_min: 0.6}
replay:
  start: [1.5, -3.2, 0.0]
  controller: {kind: rt}
  image_noise_std: 1.0
memory_seed: 0
sweep_seeds: 3
