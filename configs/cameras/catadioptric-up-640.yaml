# A catadioptric camera looking up into a convex mirror, 640x640, as one central camera
# (unified model). The mirror's apex reflects what lies straight below it (the robot), so the
# image centre sees down: the model's optical axis points down, T_base_cam = Ry(90 deg) R_level,
# i.e. --mount 0,90,0 (image up points forward). The mirror's field of view is the model's:
# with xi = 2 > 1 only bearings within acos(-1/xi) = 120 deg of the axis are imaged, a disc of
# f / sqrt(xi^2 - 1) = 310 px radius (the valid mask), from the floor below the robot out to 30 deg
# above the horizon, all round. Optical centre 1 m above the floor on the robot's axis.
cam0:
  camera_model: omni
  intrinsics: [2.0, 537.0, 537.0, 319.5, 319.5]
  distortion_model: radtan
  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
  resolution: [640, 640]
  T_base_cam:
  - [0.0, -1.0, 0.0, 0.0]
  - [-1.0, 0.0, 0.0, 0.0]
  - [0.0, 0.0, -1.0, 1.0]
  - [0.0, 0.0, 0.0, 1.0]
