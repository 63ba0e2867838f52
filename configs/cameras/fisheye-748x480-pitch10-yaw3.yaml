# fisheye-748x480 (the same lens, see that file) mounted pitched 10 deg down and yawed 3 deg left:
# T_base_cam = Rz(3 deg) Ry(10 deg) R_level, i.e. --mount 0,10,3 (docs/method.md section 1),
# the optical centre 1 m above the floor on the robot's axis (the simulator's camera height).
cam0:
  camera_model: omni
  intrinsics: [1.517861120472313, 525.2722242807359, 524.9280900244004, 384.66159921388135,
    238.9022130226221]
  distortion_model: radtan
  distortion_coeffs: [-0.3982199308067753, 0.038624879681137946, 0.002231632137739056,
    5.345935359041793e-05]
  resolution: [748, 480]
  T_base_cam:
  - [0.052335956242943835, -0.1734101988745062, 0.9834581082132785, 0.0]
  - [-0.9986295347545738, -0.009088043428043403, 0.05154085546935876, 0.0]
  - [0.0, -0.984807753012208, -0.17364817766693033, 1.0]
  - [0.0, 0.0, 0.0, 1.0]
