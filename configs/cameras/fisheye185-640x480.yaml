# The paper's real camera (section IV-B): a Fujinon fisheye lens on a Marlin F131B looking
# forward, a 185 deg field of view, 640x480 images. No calibration of it is published, so this is
# a model of such a lens, not a calibration: Kannala-Brandt (Kalibr pinhole + equidistant) with
# k1..k4 = 0, i.e. the ideal equidistant fisheye r = f theta that fisheye lenses of this kind are
# designed to, which no other model of visnav's gives exactly (the unified model with xi = 1 is
# stereographic-like, and it and the double sphere / EUCM would need fitting to an assumed lens).
# Image circle: the 185 deg circle spans the 640 px width (92.5 deg at 320 px from the centre):
#   fx = fy = 320 / radians(92.5) = 198.21 px/rad, principal point at the sensor's centre,
# so the horizontal field, the one the robot's planar epipoles live in, is the paper's 185 deg,
# and the 480 px height sees +-69.4 deg. The top and bottom of the circle are cut by the sensor;
# the model has no image-circle mask, so its corners (400 px out) see 115.6 deg off the axis
# where a real lens of 185 deg images nothing.
cam0:
  camera_model: pinhole
  intrinsics: [198.21, 198.21, 319.5, 239.5]
  distortion_model: equidistant
  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
  resolution: [640, 480]
