# A real fisheye (748x480), calibrated from 15 photographs of a chessboard (8x6 inner corners,
# 117 mm squares) kept outside the repository, written by
#   visnav calibrate IMAGES/*.jpg --pattern 8x6 --square 0.117
# (cv2.omnidir.calibrate run to convergence: RMS 0.095 px over 15 views; stopped at 200
# iterations it gives xi 1.335, fx 487 with the same rays at every corner).
cam0:
  camera_model: omni
  intrinsics: [1.517861120472313, 525.2722242807359, 524.9280900244004, 384.66159921388135,
    238.9022130226221]
  distortion_model: radtan
  distortion_coeffs: [-0.3982199308067753, 0.038624879681137946, 0.002231632137739056,
    5.345935359041793e-05]
  resolution: [748, 480]
